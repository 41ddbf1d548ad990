"""agas_common: the plumbing every AGAS node shares (no message definitions)."""
