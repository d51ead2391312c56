"""loadshare."""
