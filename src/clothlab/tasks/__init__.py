"""Tasks: one file per environment, registered with Gymnasium under ``clothlab/...`` ids."""
