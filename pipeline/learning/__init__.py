"""The learners and their training recipe, shared by the train, select, curve and heldout
stages."""
