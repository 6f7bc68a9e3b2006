"""The curve stage: s_HLP on unseen participants against the number of training participants."""
