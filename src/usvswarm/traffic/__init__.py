"""usvswarm.traffic: ships in the harbour and the swarm's COLREGs behaviour.

* :mod:`~usvswarm.traffic.ships`: scripted ship motion (shuttles, constant course);
* :mod:`~usvswarm.traffic.ais`: NMEA AIVDM/AIVDO replay (pyais);
* :mod:`~usvswarm.traffic.encounter`: CPA/TCPA, COLREGs encounter classification;
* :mod:`~usvswarm.traffic.domain`: hull and ship-domain ellipses, last-resort repulsion;
* :mod:`~usvswarm.traffic.sbmpc`: scenario-based MPC for the swarm as one vessel;
* :mod:`~usvswarm.traffic.metrics`: ship distances, collisions, encounters, compliance;
* the 22 Imazu (1987) encounters are run by :mod:`usvswarm.imazu` (it composes runs).
"""
