"""``scraperflow scenario show|export``."""

from __future__ import annotations

from pathlib import Path

import click

from scraperflow.cli import main
from scraperflow.io import write_text
from scraperflow.scenario import load_scenario, scenario_to_toml


@main.group()
def scenario() -> None:
    """Show or export scenarios (the embedded case study when no file is given)."""


@scenario.command("show")
@click.argument("scenario_file", required=False, type=click.Path(dir_okay=False, path_type=Path))
def show(scenario_file: Path | None) -> None:
    """Print the validated scenario (defaults filled in) as TOML."""
    click.echo(scenario_to_toml(load_scenario(scenario_file)), nl=False)


@scenario.command("export")
@click.argument("out_file", type=click.Path(dir_okay=False, path_type=Path))
@click.option("--from", "source", type=click.Path(dir_okay=False, path_type=Path), default=None,
              help="Scenario to export (default: the embedded case study).")
def export(out_file: Path, source: Path | None) -> None:
    """Write a scenario as an editable TOML file."""
    write_text(out_file, scenario_to_toml(load_scenario(source)))
    click.echo(f"wrote {out_file}")
