"""The command line and the maintainers' tools: the package's top layer.

Nothing in ``sb3_teampref`` imports this package (``setup.cfg``'s ``[importlinter]`` contract):
it holds the argument parsing of the commands and calls the library below it.

* :mod:`sb3_teampref.cli.main`: ``sb3-teampref`` (also ``python -m sb3_teampref.cli`` and
  ``python -m sb3_teampref.zoo``), which dispatches to the experiment grids, the zoo runs'
  plots and rl_zoo3's scripts;
* :mod:`sb3_teampref.cli.train_oracle`: ``python -m sb3_teampref.humans.train_oracle``, the
  SAC experts behind the shipped human oracles;
* :mod:`sb3_teampref.cli.diversity`: ``python -m sb3_teampref.humans.diversity``, how
  differently the oracles of a flexibility set behave;
* :mod:`sb3_teampref.cli.evaluation`: ``python -m sb3_teampref.evaluation``, the team sanity band.

The older ``python -m`` paths run these modules by name (``runpy``), so that the library
modules they name never import the CLI.
"""

from sb3_teampref.cli.main import main

__all__ = ["main"]
