"""Parameter dataclasses of usvswarm (numba-free: stdlib and numpy only)."""
