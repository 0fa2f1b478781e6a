"""The Typer application, its error handler and the options every command spells the same way.

Help is plain text (no rich markup, which ate ``[default: ...]``): every default shows, no
type noise (``<bool>``, ``<list[str]>``, ``{spec}``); ``-h`` is ``--help``. Nothing heavy is
imported here: the simulator, numba, h5py, matplotlib and pint load inside the commands, so
that ``ehbench --help`` stays fast (tests/test_cli_conventions.py).
"""

from __future__ import annotations

import functools
from collections.abc import Callable
from pathlib import Path
from typing import Annotated, Any, TypeVar

import typer
from typer.core import TyperArgument, TyperCommand

from ehbench.core.errors import EhbenchError

F = TypeVar("F", bound=Callable[..., Any])


def reported(fn: F, also: tuple[type[Exception], ...] = ()) -> F:
    """The command with its errors reported on one line: ``ehbench: error: <message>`` on
    stderr, exit code ``exc.exit_code`` (2 for the foreign errors in ``also``)."""

    @functools.wraps(fn)
    def command(*args: Any, **kwargs: Any) -> Any:
        try:
            return fn(*args, **kwargs)
        except typer.Exit:  # a RuntimeError too: not one of also's
            raise
        except (EhbenchError, *also) as exc:
            typer.echo(f"ehbench: error: {exc}", err=True)
            raise typer.Exit(exc.exit_code if isinstance(exc, EhbenchError) else 2) from None

    return command  # type: ignore[return-value]


class _Argument(TyperArgument):
    """A positional argument shown by its metavar alone: ``SPEC``, not ``{spec}`` ``<path>``."""

    def _usage_display_name(self) -> str:
        return self.display_name_raw + ("..." if self.nargs != 1 else "")

    def display_type_rich(self, ctx: Any) -> str | None:
        return None


class _Command(TyperCommand):
    """A command whose arguments show as :class:`_Argument`."""

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        for param in self.params:
            if type(param) is TyperArgument:
                param.__class__ = _Argument


HELP = "Simulated electrohydraulic force-control rig: run, study, report, regress."
CONTEXT = {"help_option_names": ["-h", "--help"], "max_content_width": 100}


class _Typer(typer.Typer):
    """A Typer whose commands report their errors through :func:`reported`."""

    def command(  # type: ignore[override]
        self, *args: Any, also: tuple[type[Exception], ...] = (), **kwargs: Any
    ) -> Callable[[F], F]:
        register = super().command(*args, cls=_Command, **kwargs)

        def decorator(fn: F) -> F:
            register(reported(fn, also))
            return fn

        return decorator


def sub_app(help_text: str) -> _Typer:
    """A command group with the conventions of the main app (plain help, ``-h``)."""
    return _Typer(
        no_args_is_help=True, rich_markup_mode=None, context_settings=CONTEXT, help=help_text
    )


app = _Typer(
    add_completion=True,
    no_args_is_help=True,
    pretty_exceptions_enable=False,
    rich_markup_mode=None,
    context_settings=CONTEXT,
    help=HELP,
)


def _version(value: bool) -> None:
    if value:
        from ehbench import __version__

        typer.echo(f"ehbench {__version__}")
        raise typer.Exit()


@app.callback()
def _root(
    version: Annotated[
        bool,
        typer.Option("--version", callback=_version, is_eager=True, help="Print the version."),
    ] = False,
) -> None:
    """Simulated electrohydraulic force-control rig: run, study, report, regress."""


def fail(message: str) -> None:
    """One-line error on stderr, exit code 2."""
    typer.echo(f"ehbench: error: {message}", err=True)
    raise typer.Exit(2)


def one_format(**flags: bool) -> str | None:
    """The one output format chosen among ``--json``, ``--csv``, ``--md`` ...; exit 2 if
    several."""
    chosen = [name for name, on in flags.items() if on]
    if len(chosen) > 1:
        fail(f"--{' and --'.join(chosen)}: choose one output format")
    return chosen[0] if chosen else None


# --- the options every command spells the same way ---------------------------------------

SetOpt = Annotated[
    list[str] | None,
    typer.Option(
        "--set", metavar="KEY=VALUE", help="Override a spec value: key.path=value (repeatable)."
    ),
]
SpecArg = Annotated[Path, typer.Argument(metavar="SPEC", help="Study spec (YAML).")]
ResultsArg = Annotated[Path, typer.Argument(metavar="RESULTS", help="Results file (HDF5).")]
QuietOpt = Annotated[bool, typer.Option("-q", "--quiet", help="No progress lines.")]
StudyOpt = Annotated[
    list[str] | None,
    typer.Option("--study", metavar="NAME", help="Only this study (repeatable)."),
]
JsonOpt = Annotated[bool, typer.Option("--json", help="Print JSON.")]
CsvOpt = Annotated[bool, typer.Option("--csv", help="Print CSV.")]
MdOpt = Annotated[bool, typer.Option("--md", help="Print Markdown.")]
MaxCasesOpt = Annotated[
    int,
    typer.Option(
        "--max-cases",
        min=1,
        metavar="N",
        help="Refuse a study that expands to more cases than this.",
    ),
]
SalvageOpt = Annotated[
    Path | None,
    typer.Option(
        "--salvage",
        metavar="OUT",
        help="Copy what is still readable of a damaged results file to OUT and report it.",
    ),
]


def out_opt(what: str) -> Any:
    """The ``-o/--out PATH`` option, its help ``what`` (with its default, if any)."""
    return typer.Option("-o", "--out", metavar="PATH", help=what)


def main(argv: list[str] | None = None) -> Any:
    """Console entry point."""
    return app(args=argv, standalone_mode=True)
