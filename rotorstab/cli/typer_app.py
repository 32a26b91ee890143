"""The typer app every command registers on, its ``--version`` and each command's ``-h``.

Also the conventions of the help text: flags shown without a type (:data:`FLAG`), the
Floquet method names filled in only when help is shown (:data:`METHOD_NAMES`), and a
required argument written as a bare name on the usage line.
"""

from __future__ import annotations

from typing import Annotated, Any

import typer

from rotorstab import __version__

__all__ = ["FLAG", "METHOD_NAMES", "HelpFlag", "app"]

app = typer.Typer(
    name="rotorstab",
    help="Flap-lag stability maps of rotor blades in forward flight (Chebyshev-Floquet).",
    no_args_is_help=True,
    add_completion=False,
    # A bug should show a plain traceback, not a page of rich-rendered locals.
    pretty_exceptions_enable=False,
    # Docstring paragraphs are wrapped to the terminal, not at their source line breaks.
    rich_markup_mode="markdown",
    # -h/--help is declared on each command as a plain flag (HelpFlag below).
    add_help_option=False,
)


#: Shown instead of a type for options that take no value: typer ≥ 0.29 labels flags
#: ``<bool>``, as if ``--quiet true`` were the way to give them.
FLAG = ""


#: Stands in an option's help for the registry's method names, filled in only when
#: help is shown: ``rotorstab --help`` and ``--version`` never import the numerics.
METHOD_NAMES = "{method-names}"


def _method_names() -> str:
    from rotorstab.floquet import METHODS

    return ", ".join(METHODS)


def _plain_usage_name(self: Any) -> str:
    # typer 0.29 writes a required argument as {CASE.yaml} on the usage line, which reads
    # like a set of choices; the convention is a bare name, [NAME] when optional.
    name = self.display_name_raw
    name = name if self.required else f"[{name}]"
    return name + ("..." if self.nargs != 1 else "")


if hasattr(typer.core.TyperArgument, "_usage_display_name"):
    typer.core.TyperArgument._usage_display_name = _plain_usage_name


def _show_help(ctx: typer.Context, value: bool) -> None:
    if value and not ctx.resilient_parsing:
        for param in ctx.command.params:
            text = getattr(param, "help", None)
            if text and METHOD_NAMES in text:
                param.help = text.replace(METHOD_NAMES, _method_names())
        typer.echo(ctx.get_help())
        raise typer.Exit()


#: -h/--help of every command (typer's own would be labelled ``<bool>`` too).
HelpFlag = Annotated[
    bool,
    typer.Option(
        "--help",
        "-h",
        is_eager=True,
        expose_value=False,
        callback=_show_help,
        metavar=FLAG,
        help="Show this message and exit.",
    ),
]


def _version_callback(value: bool) -> None:
    if value:
        typer.echo(f"rotorstab {__version__}")
        raise typer.Exit()


@app.callback()
def _root(
    version: Annotated[
        bool | None,
        typer.Option(
            "--version",
            callback=_version_callback,
            is_eager=True,
            metavar=FLAG,
            help="Print the version and exit.",
        ),
    ] = None,
    help_: HelpFlag = False,
) -> None:
    """Flap-lag stability maps of rotor blades in forward flight (Chebyshev-Floquet)."""
