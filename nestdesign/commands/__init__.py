"""Sub-commands of the ``nestdesign`` CLI, one module each (discovered by :mod:`nestdesign.cli`).

A command module defines ``NAME``, ``HELP``, ``add_arguments(parser)`` and ``run(args) -> int``.
``ORDER`` fixes the order in ``nestdesign --help``.
"""

ORDER = ["run", "inspect", "fit", "fit-matrix", "show", "schema", "analyze", "tune", "export", "import-foton",
         "simulate", "montecarlo", "report"]
