"""usvswarm.sensing: what each vehicle perceives of its neighbours, and the safety filter.

Issue #10. Kernels over whole-swarm arrays (numba), used by :mod:`usvswarm.sim.engine`:

* :mod:`~usvswarm.sensing.rng`: counter-based random numbers (a hash of seed and indices),
  so every pair's packet loss and relative-sensor noise is reproducible without storing
  an N x N state;
* :mod:`~usvswarm.sensing.neighbours`: candidate neighbour lists (CSR) from a cell list;
* :mod:`~usvswarm.sensing.comm`: broadcasts with rate, latency, loss and radio range, the
  last state heard from each neighbour, dead-reckoned, and its age; the relative sensor;
* :mod:`~usvswarm.sensing.aggregate`: Eqs. (13)-(17) over perceived neighbours;
* :mod:`~usvswarm.sensing.barrier`: the uncertainty- and lag-aware barrier filter.

Parameters: :mod:`usvswarm.params.sensing`.
"""
