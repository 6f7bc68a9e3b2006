"""Select stage: the learned path selector per mode and fold, from nested training groups;
the learning curve (`hlp curve`)."""
