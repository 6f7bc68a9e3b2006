"""The HLP algorithm, pure and I/O-free (filled by the segment, evaluate and deploy issues)."""
