"""Ingest stage: the raw VR dataset into validated Parquet tables, MCAP copies and rerun."""
