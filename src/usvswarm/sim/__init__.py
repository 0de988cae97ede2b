"""usvswarm.sim."""
