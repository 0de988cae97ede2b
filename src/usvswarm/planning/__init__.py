"""usvswarm.planning."""
