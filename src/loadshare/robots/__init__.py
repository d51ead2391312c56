"""Robot descriptions shipped with loadshare (URDF files, data only)."""
