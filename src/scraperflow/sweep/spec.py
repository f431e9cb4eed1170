"""Sweep specification files: pydantic v2 models of the TOML input (``scraperflow sweep SPEC.toml``).

A spec names a base scenario (a TOML path relative to the spec, or the embedded case study),
the scenario keys to vary (dotted, e.g. ``face.length_m``) with a range or a distribution,
the design (grid, Latin hypercube, Sobol points or a Saltelli sample for Sobol indices),
what to run at every point (one ``pass`` or an ``optimize`` run) and the outputs to keep.
Unknown keys are errors; every error names the dotted field and its unit (exit code 2).

Example::

    schema_version = 1
    name = "length-x-inclination"
    base_scenario = "my-face.toml"          # omitted: the embedded case study
    [parameters."face.length_m"]
    low = 200.0
    high = 500.0
    levels = 4
    [design]
    kind = "grid"
    [run]
    kind = "pass"
    [outputs]
    keep = ["specific_energy_kwh_per_t", "peak_power_kw"]

Responses are kept in the units every other command prints: powers in kW (``*_kw``), forces
in kN (``*_kn``), with the unit in the column name. The SI names of 0.2 (``peak_power_w``,
``max_chain_tension_n``, ...) are still read, with a warning naming the column they now give.
"""

from __future__ import annotations

import difflib
import logging
import math
import tomllib
from enum import StrEnum
from pathlib import Path
from typing import Annotated, Any

import annotated_types as at
from pydantic import AfterValidator, BaseModel, ConfigDict, Field, ValidationError, field_validator, model_validator

from scraperflow.errors import ScenarioError
from scraperflow.passmodel import PassSummary
from scraperflow.scenario import PROFILES, Scenario, apply_profile, load_scenario, unit_of

#: Version of the sweep-spec schema.
SWEEP_SCHEMA_VERSION = 1
#: Scenario sections whose keys a sweep may vary (optimiser and numerics settings are not physics inputs).
VARIABLE_SECTIONS = ("face", "coal", "shearer", "conveyor", "resistance", "drives", "speeds", "limits", "lump")
#: Speed keys: points that differ only in these share one vectorised evaluation.
SPEED_KEYS = ("speeds.haulage_speed_m_per_min", "speeds.chain_speed_m_per_min", "speeds.drum_speed_r_per_min")
log = logging.getLogger("scraperflow.sweep")


def _output_name(si_name: str) -> tuple[str, float]:
    """The column name and scale of a response kept by a sweep: W -> kW, N -> kN (1e-3), else as is."""
    for si, shown in (("_w", "_kw"), ("_n", "_kn")):
        if si_name.endswith(si):
            return si_name[: -len(si)] + shown, 1e-3
    return si_name, 1.0


#: Column name of each response a sweep can keep -> (``PassSummary`` response name, scale to the column's unit).
OUTPUT_SOURCES: dict[str, tuple[str, float]] = {_output_name(n)[0]: (n, _output_name(n)[1])
                                                 for n in PassSummary.response_names()}
#: Responses a sweep can keep, as written: the scalar fields of :class:`~scraperflow.passmodel.PassSummary`
#: with powers in kW and forces in kN.
RESPONSES = tuple(OUTPUT_SOURCES)
#: The 0.2 SI names of the responses now kept in kW or kN -> their column name now.
RENAMED_RESPONSES = {si: name for name, (si, scale) in OUTPUT_SOURCES.items() if si != name}
#: Default outputs: energy per tonne, peak power, maximum chain tension, steady load behind the shearer.
DEFAULT_OUTPUTS = ("specific_energy_kwh_per_t", "peak_power_kw", "max_chain_tension_kn", "steady_load_kg_per_m",
                   "peak_load_kg_per_m")


class Distribution(StrEnum):
    """Marginal distribution of a varied input."""

    UNIFORM = "uniform"
    NORMAL = "normal"
    TRIANGULAR = "triangular"


class DesignKind(StrEnum):
    """How points are placed: full grid, Latin hypercube, scrambled Sobol, or a Saltelli sample."""

    GRID = "grid"
    LHS = "lhs"
    SOBOL = "sobol"
    SALTELLI = "saltelli"


class RunKind(StrEnum):
    """What is run at every point."""

    PASS = "pass"
    OPTIMIZE = "optimize"
    CYCLE = "cycle"


class SpecModel(BaseModel):
    """Base of the spec sections: unknown keys forbidden, strict types, finite numbers, frozen."""

    model_config = ConfigDict(extra="forbid", strict=True, allow_inf_nan=False, frozen=True)


def _known_profile(v: str) -> str:
    if v not in PROFILES:
        raise ValueError(f"unknown profile {v!r}; choose one of {', '.join(PROFILES)}")
    return v


#: A modelling profile name of a spec (``physical`` or ``paper_faithful``), checked when read.
ProfileName = Annotated[str, AfterValidator(_known_profile)]


def field_range(key: str) -> tuple[float, float]:
    """Valid range [low, high] of a dotted scenario key, from its pydantic bounds (−inf/inf if open).

    Raises
    ------
    ValueError
        If the key is not a numeric field of a variable section.
    """
    parts = key.split(".")
    if len(parts) != 2 or parts[0] not in VARIABLE_SECTIONS:
        raise ValueError(f"must be a dotted scenario key 'section.key' with section one of "
                         f"{', '.join(VARIABLE_SECTIONS)}, got {key!r}")
    section_type = Scenario.model_fields[parts[0]].annotation
    fields = section_type.model_fields
    if parts[1] not in fields:
        close = difflib.get_close_matches(parts[1], list(fields), n=1, cutoff=0.6)
        hint = f"; did you mean {parts[0]}.{close[0]}?" if close else ""
        raise ValueError(f"{key!r} is not a key of the scenario section [{parts[0]}]{hint}")
    info = fields[parts[1]]
    if info.annotation not in (float, float | None):
        raise ValueError(f"{key!r} is not a real-valued scenario key (only float keys can be varied)")
    lo, hi = -math.inf, math.inf
    for m in info.metadata:
        if isinstance(m, (at.Ge, at.Gt)):
            lo = float(getattr(m, "ge", getattr(m, "gt", lo)))
        if isinstance(m, (at.Le, at.Lt)):
            hi = float(getattr(m, "le", getattr(m, "lt", hi)))
    return lo, hi


class Parameter(SpecModel):
    """One varied (or uncertain) scenario input, in the unit of its key.

    ``low``/``high`` bound a uniform or triangular input and truncate a normal one (default:
    the key's valid range). ``levels`` is the number of grid values (grid designs only).
    """

    low: float | None = Field(None, description="lower bound [unit of the key]")
    high: float | None = Field(None, description="upper bound [unit of the key]")
    distribution: Distribution = Field(Distribution.UNIFORM, strict=False)
    mean: float | None = Field(None, description="normal: mean [unit of the key]")
    sd: float | None = Field(None, gt=0, description="normal: standard deviation [unit of the key]")
    mode: float | None = Field(None, description="triangular: most likely value [unit of the key]")
    levels: int | None = Field(None, ge=2, le=1000, description="grid: number of equally spaced values")

    def resolved(self, key: str) -> "Parameter":
        """The parameter with its bounds filled from the key's valid range and checked against it.

        Raises ``ValueError`` with a ``"sub|message"`` text for the formatter.
        """
        vlo, vhi = field_range(key)
        unit = unit_of(key.split(".")[-1])
        lo = self.low if self.low is not None else vlo
        hi = self.high if self.high is not None else vhi
        if self.low is not None and self.low < vlo:
            raise ValueError(f"low|{self.low:g} {unit} is below the valid range of {key} ({vlo:g}…{vhi:g} {unit})")
        if self.high is not None and self.high > vhi:
            raise ValueError(f"high|{self.high:g} {unit} is above the valid range of {key} ({vlo:g}…{vhi:g} {unit})")
        if not (math.isfinite(lo) and math.isfinite(hi)):
            raise ValueError(f"low|{key} has an open valid range: give low and high")
        if not lo < hi:
            raise ValueError(f"high|must be greater than low ({lo:g} {unit}), got {hi:g}")
        d = self.distribution
        if d is Distribution.NORMAL:
            if self.mean is None or self.sd is None:
                raise ValueError("mean|a normal input needs mean and sd")
            if not lo <= self.mean <= hi:
                raise ValueError(f"mean|{self.mean:g} {unit} lies outside the truncation range {lo:g}…{hi:g} {unit}")
        elif self.mean is not None or self.sd is not None:
            raise ValueError(f"mean|mean and sd belong to a normal input, not a {d.value} one")
        if d is Distribution.TRIANGULAR:
            if self.mode is None or not lo <= self.mode <= hi:
                raise ValueError(f"mode|a triangular input needs low <= mode <= high ({lo:g}…{hi:g} {unit})")
        elif self.mode is not None:
            raise ValueError(f"mode|mode belongs to a triangular input, not a {d.value} one")
        if d is Distribution.UNIFORM and (self.low is None or self.high is None):
            raise ValueError("low|a uniform input needs low and high")
        return self.model_copy(update={"low": float(lo), "high": float(hi)})


def check_parameters(params: dict[str, Parameter]) -> dict[str, Parameter]:
    """Resolve every parameter (bounds from the scenario schema); errors name ``key.sub``."""
    if not params:
        raise ValueError("|at least one parameter is needed")
    out = {}
    for key, p in params.items():
        try:
            out[key] = p.resolved(key)
        except ValueError as err:
            msg = str(err)
            sub, text = msg.split("|", 1) if "|" in msg else ("", msg)
            raise ValueError(f"{key}{'.' + sub if sub else ''}|{text}") from None
    return out


class Design(SpecModel):
    """Point design. ``points``: LHS/Sobol point count, or the Saltelli base sample N (N(d + 2) runs)."""

    kind: DesignKind = Field(DesignKind.GRID, strict=False)
    points: int | None = Field(None, ge=2, le=10_000_000)
    seed: int = Field(0, ge=0, le=2**32 - 1)


class RunSpec(SpecModel):
    """What runs at every point: a ``pass`` (scenario speeds or the speeds given here) or ``optimize``."""

    kind: RunKind = Field(RunKind.PASS, strict=False)
    haulage_speed_m_per_min: float | None = Field(None, gt=0, le=30.4)
    chain_speed_m_per_min: float | None = Field(None, gt=0, le=150.0)
    drum_speed_r_per_min: float | None = Field(None, gt=0, le=53.6)
    population_size: int = Field(40, ge=4, le=10000)
    generations: int = Field(40, ge=1, le=100000)
    seed: int = Field(0, ge=0, le=2**32 - 1)

    @field_validator("kind", mode="after")
    @classmethod
    def _no_cycle(cls, v: RunKind) -> RunKind:
        if v is RunKind.CYCLE:
            raise ValueError("'cycle' is not available yet: the cut-cycle model (docs/model.md §14) is not "
                             "implemented; use 'pass' or 'optimize'")
        return v

    @model_validator(mode="after")
    def _checks(self):
        if self.population_size % 2:
            raise ValueError("population_size|must be even")
        if self.kind is RunKind.OPTIMIZE and self.speeds():
            raise ValueError("haulage_speed_m_per_min|an 'optimize' run chooses the speeds: give none")
        return self

    def speeds(self) -> dict[str, float]:
        """The speeds given for a pass, as ``speeds`` section keys (input units)."""
        return {k: v for k in ("haulage_speed_m_per_min", "chain_speed_m_per_min", "drum_speed_r_per_min")
                if (v := getattr(self, k)) is not None}


class Outputs(SpecModel):
    """Responses to keep (names of :class:`~scraperflow.passmodel.PassSummary` fields or ``g_*``)."""

    keep: list[str] = Field(default_factory=lambda: list(DEFAULT_OUTPUTS), min_length=1)

    @field_validator("keep", mode="after")
    @classmethod
    def _known(cls, v: list[str]) -> list[str]:
        renamed = {n: RENAMED_RESPONSES[n] for n in v if n in RENAMED_RESPONSES}
        if renamed:
            log.warning("outputs.keep: " + ", ".join(f"{old!r} is now kept as {new!r} ({unit_of(new)})"
                                                     for old, new in renamed.items()))
            v = [renamed.get(n, n) for n in v]
        for name in v:
            if name not in RESPONSES:
                close = difflib.get_close_matches(name, RESPONSES, n=1, cutoff=0.6)
                hint = f"; did you mean {close[0]!r}?" if close else f"; one of {', '.join(RESPONSES)}"
                raise ValueError(f"unknown response {name!r}{hint}")
        if len(set(v)) != len(v):
            raise ValueError("a response is named twice")
        return v


class Execution(SpecModel):
    """How points are grouped into Dask tasks. ``batch_size = 0``: chosen from the point count and workers."""

    batch_size: int = Field(0, ge=0, le=1_000_000)


class SweepSpec(SpecModel):
    """A complete sweep specification (see the module docstring)."""

    schema_version: int = Field(SWEEP_SCHEMA_VERSION, ge=1, le=SWEEP_SCHEMA_VERSION)
    name: str = "sweep"
    base_scenario: str | None = Field(None, description="scenario TOML, relative to the spec; none: case study")
    profile: ProfileName = "physical"
    parameters: dict[str, Parameter]
    design: Design = Design()
    run: RunSpec = RunSpec()
    outputs: Outputs = Outputs()
    execution: Execution = Execution()

    @field_validator("parameters", mode="after")
    @classmethod
    def _parameters(cls, v: dict[str, Parameter]) -> dict[str, Parameter]:
        return check_parameters(v)

    @model_validator(mode="after")
    def _cross(self):
        kind = self.design.kind
        keys = list(self.parameters)
        if kind is DesignKind.GRID:
            for key, p in self.parameters.items():
                if p.levels is None:
                    raise ValueError(f"parameters.{key}.levels|a grid design needs levels for every parameter")
                if p.distribution is not Distribution.UNIFORM:
                    raise ValueError(f"parameters.{key}.distribution|a grid places equally spaced levels between "
                                     f"low and high and cannot honour a {p.distribution.value} distribution; "
                                     "use design kind lhs, sobol or saltelli")
            if self.design.points is not None:
                raise ValueError("design.points|a grid design takes its size from the levels; remove points")
        else:
            if self.design.points is None:
                raise ValueError(f"design.points|a {kind.value} design needs a point count")
            n = self.design.points
            if kind in (DesignKind.SOBOL, DesignKind.SALTELLI) and n & (n - 1):
                raise ValueError(f"design.points|a {kind.value} design keeps its balance only with a power of 2 "
                                 f"points, got {n} (use {1 << (n.bit_length() - 1)} or {1 << n.bit_length()})")
            for key, p in self.parameters.items():
                if p.levels is not None:
                    raise ValueError(f"parameters.{key}.levels|levels belong to a grid design, not {kind.value}")
        speed_keys = [k for k in keys if k in SPEED_KEYS]
        if speed_keys and self.run.kind is RunKind.OPTIMIZE:
            raise ValueError(f"parameters.{speed_keys[0]}|an 'optimize' run chooses the speeds; do not vary them")
        for k in speed_keys:
            if k.split(".")[1] in self.run.speeds():
                raise ValueError(f"parameters.{k}|is both varied and fixed in [run]")
        return self

    def n_points(self) -> int:
        """Number of design points (Saltelli: N(d + 2))."""
        if self.design.kind is DesignKind.GRID:
            return math.prod(p.levels for p in self.parameters.values())
        if self.design.kind is DesignKind.SALTELLI:
            return self.design.points * (len(self.parameters) + 2)
        return self.design.points


_ROOTS = ("parameters.", "uncertain.", "design.", "run.", "outputs.", "execution.", "sample.", "objective.",
          "constraints.", "optimizer.")
_BOUND_FIELDS = ("low", "high", "mean", "sd", "mode")


def _unit_for(path: str) -> str:
    """Unit of the field at a dotted ``path``: a parameter and its bounds take the unit of the scenario key."""
    parts = path.split(".")
    if parts[0] in ("parameters", "uncertain") and len(parts) >= 3:
        if len(parts) == 3 or parts[3] in _BOUND_FIELDS:
            return unit_of(parts[2])
        return "-"
    return unit_of(parts[-1])


def _join(loc: list[str], sub: str) -> str:
    root = ".".join(loc)
    if not sub:
        return root
    if sub.startswith(_ROOTS) or not root:
        return sub
    return f"{root}.{sub}"


def format_spec_error(err: ValidationError, what: str = "sweep spec") -> ScenarioError:
    """One :class:`ScenarioError` naming each invalid field with its unit (like the scenario loader).

    Validators raise ``"path|message"``; a path that starts with a top-level key is absolute,
    any other is relative to the location pydantic reports.
    """
    lines, first = [], None
    for e in err.errors():
        loc = [str(p) for p in e["loc"] if not isinstance(p, int)]
        msg = e["msg"].removeprefix("Value error, ")
        sub = ""
        if "|" in msg and e["type"] == "value_error":
            sub, msg = msg.split("|", 1)
        path = _join(loc, sub) or what
        if e["type"] == "extra_forbidden":
            msg = f"unknown key (not part of the {what} schema)"
        got = e.get("input")
        got_txt = ("" if e["type"] in ("extra_forbidden", "missing", "value_error") or isinstance(got, dict)
                   else f" (got {got!r})")
        unit = _unit_for(path)
        unit_txt = "" if e["type"] == "extra_forbidden" else (f" [{unit}]" if unit != "-" else " [dimensionless]")
        lines.append(f"{path}{unit_txt}: {msg}{got_txt}")
        first = first or path
    text = lines[0] if len(lines) == 1 else f"invalid {what}:\n  " + "\n  ".join(lines)
    return ScenarioError(first or what, lines[0], text=text)


def read_toml(path: str | Path, what: str) -> dict[str, Any]:
    """Read a TOML file (errors are :class:`ScenarioError` naming the file)."""
    p = Path(path)
    if not p.is_file():
        raise ScenarioError(what, f"file not found: {p}")
    try:
        return tomllib.loads(p.read_text(encoding="utf-8"))
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as err:
        raise ScenarioError(what, f"{p} is not valid TOML: {err}") from None


def sweep_spec_from_dict(data: dict[str, Any]) -> SweepSpec:
    """Validate a mapping (as read from TOML) into a :class:`SweepSpec`."""
    try:
        return SweepSpec.model_validate(data)
    except ValidationError as err:
        raise format_spec_error(err) from None


def base_scenario_of(base: str | None, profile: str, spec_dir: Path) -> Scenario:
    """The base scenario: a TOML path relative to ``spec_dir``, or the case study; profile applied."""
    path = None if base is None else (spec_dir / base)
    try:
        scenario = load_scenario(path)
    except ScenarioError as err:
        raise ScenarioError(f"base_scenario: {err.field}", err.message,
                            text=f"base_scenario ({path}): {err}") from None
    return apply_profile(scenario, profile)


def load_sweep_spec(path: str | Path) -> tuple[SweepSpec, Scenario]:
    """Read and validate a sweep spec and its base scenario.

    Returns
    -------
    (SweepSpec, Scenario)
        The spec and the base scenario (profile applied).

    Raises
    ------
    ScenarioError
        Naming the field and its unit (the CLI exits with code 2).
    """
    p = Path(path)
    spec = sweep_spec_from_dict(read_toml(p, "sweep spec"))
    return spec, base_scenario_of(spec.base_scenario, spec.profile, p.parent)
