"""The ``ehbench`` command line: each command translates its arguments into one library call.

Bad input (a spec, an override, a path) prints one line ``ehbench: error: ...`` naming the key
path and what was expected, and exits with code 2 (1 for a run that could not go on); no
traceback. One handler does it for every command (:func:`ehbench.cli._app.reported`): any
:class:`ehbench.core.errors.EhbenchError` (exit code: its ``exit_code``), and the foreign
errors a command names in ``also=``.

Modules by command group: :mod:`~ehbench.cli._app` (the app, the shared options),
:mod:`~ehbench.cli.single` (simulate, tune, identify), :mod:`~ehbench.cli.studies`
(validate, run, analyse), :mod:`~ehbench.cli.results` (metrics, show, report),
:mod:`~ehbench.cli.diff`, :mod:`~ehbench.cli.checks` (onset, regress, baseline). The entry
points are ``ehbench.cli:app`` and ``ehbench.cli:main``, reached from the ``ehbench`` script
through :mod:`ehbench.__main__` (which may start the workers' fork server first); docs/cli.md
lists the commands.
"""

from ehbench.cli import _threads  # noqa: F401, I001 - first: before numpy is imported

# importing the command modules registers their commands, in the order of --help
from ehbench.cli import single, studies, results, diff, checks  # noqa: F401, I001
from ehbench.cli._app import app, fail, main, reported
from ehbench.cli.studies import analyse_sampled

__all__ = ["analyse_sampled", "app", "fail", "main", "reported"]
