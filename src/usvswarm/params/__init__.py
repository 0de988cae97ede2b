"""usvswarm.params: every parameter dataclass, numba-free.

Modules here import only the standard library, numpy and :mod:`usvswarm.errors`, so loading
a scenario (or the CLI) never compiles or loads a kernel. Each dataclass gives its units,
its defaults once, and the source of each default; kernels read the packed arrays built by
``as_array()``. One module per layer: ``planning``, ``guidance``, ``vehicles``, ``sim``,
``sensing``, ``traffic``.
"""
