"""A sweep's plan: its parameters, its variants, each written as a full scenario.

A **parameter** is a name, the dotted paths it sets (:mod:`lqpscen.spec.overrides`;
several paths take the same value, e.g. three ramps that must last as long), and its
values: a list, ``linspace = [lo, hi, n]``, ``logspace = [lo, hi, n]`` (geometric), or
``uniform = [lo, hi]`` (random sweeps only). On the command line ``--set PATH=V1,V2,…``
is a list (each a TOML literal; commas inside brackets or braces belong to the value)
and ``--set PATH=LO:HI:N`` a linspace (``LO:HI`` a uniform range for ``--random``).

**Grid** sweeps run every combination, the first parameter varying slowest; **random**
sweeps draw ``samples`` variants with NumPy's ``default_rng(seed)``: each parameter a
uniform draw over ``[lo, hi]`` for a range (``linspace``, ``logspace``, ``uniform``:
``logspace`` uniformly in log), else one of its values.

Every path is checked against the base scenario before anything is written or run
(:class:`~lqpscen.errors.SpecError` listing the valid keys with did-you-mean). Each
variant's values are then applied and the result checked like ``lqpscen validate``: a
variant whose values are invalid becomes a row with the failure kind ``invalid`` and
is never run; the others are written as full scenarios (every default spelled out,
relative paths made absolute) for the workers.

A sweep file is TOML::

    [sweep]
    base = "../box.toml"          # relative to the sweep file
    mode = "grid"                 # or "random" (with samples, seed)
    duration = 4.0                # s; cut every run short (optional)

    [sweep.parameters.ramp]
    paths = ["events.lift.set_weight.back_upright.over"]
    values = [0.0, 0.1, 0.2]

    [[sweep.metrics]]             # lqpscen.sweep.metrics
    name = "transition_step"
    kind = "torque_step"
    event = "lift"
    end = 1.5
"""

from __future__ import annotations

import hashlib
import json
import re
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

from lqpscen.compile.check import check
from lqpscen.errors import Diagnostic, SpecError, UsageError
from lqpscen.spec import Scenario, load, to_data
from lqpscen.spec import overrides as ov
from lqpscen.spec.source import Document, dotted, parse, read_text
from lqpscen.sweep.metrics import MetricSpec

#: The failure kind of a variant whose values do not make a valid scenario.
INVALID = "invalid"


class _Model(BaseModel):
    model_config = ConfigDict(extra="forbid")


class ParameterSpec(_Model):
    """One parameter of a sweep file (module docstring)."""

    path: str | None = Field(default=None, description="the dotted path it sets")
    paths: list[str] | None = Field(default=None, description="dotted paths set to the value")
    values: list[Any] | None = Field(default=None, description="its values")
    linspace: tuple[float, float, int] | None = Field(default=None, description="[lo, hi, n]")
    logspace: tuple[float, float, int] | None = Field(
        default=None, description="[lo, hi, n], geometric (lo, hi > 0)"
    )
    uniform: tuple[float, float] | None = Field(default=None, description="[lo, hi] (random)")

    @model_validator(mode="after")
    def _one_of_each(self) -> ParameterSpec:
        if (self.path is None) == (self.paths is None):
            raise ValueError("give exactly one of 'path' or 'paths'")
        given = [k for k in ("values", "linspace", "logspace", "uniform") if getattr(self, k)]
        if len(given) != 1:
            raise ValueError(
                "give exactly one of 'values', 'linspace', 'logspace', 'uniform' "
                f"(got {', '.join(given) or 'none'})"
            )
        if self.logspace is not None and min(self.logspace[:2]) <= 0:
            raise ValueError("logspace needs lo, hi > 0")
        for k in ("linspace", "logspace"):
            v = getattr(self, k)
            if v is not None and v[2] < 1:
                raise ValueError(f"{k}: n must be >= 1")
        return self


class SweepSpec(_Model):
    """The ``[sweep]`` table of a sweep file."""

    base: str = Field(description="the scenario to vary, relative to the sweep file")
    mode: Literal["grid", "random"] = Field(default="grid", description="grid or random")
    samples: int | None = Field(default=None, ge=1, description="variants of a random sweep")
    seed: int = Field(default=0, description="seed of a random sweep")
    duration: float | None = Field(default=None, gt=0, description="cut each run (s)")
    parameters: dict[str, ParameterSpec] = Field(min_length=1, description="by name")
    metrics: list[MetricSpec] = Field(default_factory=list, description="named metrics")


class SweepFile(_Model):
    sweep: SweepSpec


@dataclass(frozen=True)
class Parameter:
    """A parameter: ``name``, the ``paths`` it sets, its ``values`` or a ``range``
    ``(lo, hi)`` with its ``spacing`` (module docstring), and where it was written."""

    name: str
    paths: tuple[str, ...]
    values: tuple[Any, ...] = ()
    range: tuple[float, float] | None = None
    spacing: Literal["list", "linear", "log", "uniform"] = "list"
    origin: ov.Origin = ov.Origin()

    def grid(self) -> list[Any]:
        if self.spacing == "uniform":
            raise UsageError(
                f"parameter {self.name}: a uniform range LO:HI has no grid; give LO:HI:N, a "
                "list, or sweep at random (--random N)"
            )
        return list(self.values)

    def draw(self, rng: np.random.Generator) -> Any:
        if self.range is not None:
            lo, hi = self.range
            if self.spacing == "log":
                return float(np.exp(rng.uniform(np.log(lo), np.log(hi))))
            return float(rng.uniform(lo, hi))
        return self.values[int(rng.integers(len(self.values)))]


_RANGE = re.compile(r"^\s*([^:,\[\]{}]+):([^:,\[\]{}]+)(?::(\d+))?\s*$")


def _split_top(text: str) -> list[str]:
    """Split at the commas outside brackets, braces and quotes."""
    out, depth, cur, quote = [], 0, "", ""
    for ch in text:
        if quote:
            quote = "" if ch == quote else quote
        elif ch in "\"'":
            quote = ch
        elif ch in "[{":
            depth += 1
        elif ch in "]}":
            depth -= 1
        elif ch == "," and depth == 0:
            out.append(cur)
            cur = ""
            continue
        cur += ch
    out.append(cur)
    return [s.strip() for s in out]


def parse_set(text: str) -> Parameter:
    """``--set PATH=V1,V2,…`` / ``PATH=LO:HI:N`` / ``PATH=LO:HI`` → :class:`Parameter`."""
    origin = ov.Origin(f"--set {text}")
    path, sep, rhs = text.partition("=")
    path = path.strip()
    if not sep or not path or not rhs.strip():
        raise SpecError([origin.diagnostic("expected PATH=V1,V2,… or PATH=LO:HI:N")])
    m = _RANGE.match(rhs)
    if m is not None:
        try:
            lo, hi = float(m.group(1)), float(m.group(2))
        except ValueError:
            m = None
    if m is not None:
        if m.group(3) is None:
            return Parameter(path, (path,), range=(lo, hi), spacing="uniform", origin=origin)
        n = int(m.group(3))
        if n < 1:
            raise SpecError([origin.diagnostic("LO:HI:N needs N >= 1")])
        values = tuple(float(v) for v in np.linspace(lo, hi, n))
        return Parameter(path, (path,), values, (lo, hi), "linear", origin)
    values = tuple(ov.parse_value(v) for v in _split_top(rhs))
    return Parameter(path, (path,), values, origin=origin)


def parameters_from(
    params: Mapping[str, Sequence[Any] | str] | Iterable[Parameter],
) -> list[Parameter]:
    """Parameters from :class:`Parameter` objects, or a mapping path → values (a list,
    or the command line's ``"V1,V2"`` / ``"LO:HI:N"`` text)."""
    if isinstance(params, Mapping):
        out = []
        for path, values in params.items():
            if isinstance(values, str):
                out.append(parse_set(f"{path}={values}"))
            else:
                origin = ov.Origin(f"parameter {path}")
                out.append(Parameter(str(path), (str(path),), tuple(values), origin=origin))
        return out
    return list(params)


def _from_spec(name: str, p: ParameterSpec, origin: ov.Origin) -> Parameter:
    paths = tuple(p.paths) if p.paths is not None else (str(p.path),)
    if p.values is not None:
        return Parameter(name, paths, tuple(p.values), origin=origin)
    if p.uniform is not None:
        return Parameter(name, paths, range=tuple(p.uniform), spacing="uniform", origin=origin)  # type: ignore[arg-type]
    lo, hi, n = p.linspace if p.linspace is not None else p.logspace  # type: ignore[misc]
    log = p.logspace is not None
    grid = np.geomspace(lo, hi, n) if log else np.linspace(lo, hi, n)
    return Parameter(
        name, paths, tuple(float(v) for v in grid), (lo, hi), "log" if log else "linear", origin
    )


@dataclass
class Variant:
    """One variant: its ``id`` (``v000`` …), parameter ``values`` by name, and either the
    full scenario text to run or why it is ``invalid``."""

    id: str
    values: dict[str, Any]
    text: str | None = None
    invalid: str | None = None


@dataclass
class Plan:
    """Everything a sweep runs: the base, the parameters, the variants, the metrics."""

    base: Scenario
    parameters: list[Parameter]
    variants: list[Variant]
    mode: str = "grid"
    seed: int = 0
    metrics: list[MetricSpec] = field(default_factory=list)
    duration: float | None = None

    @classmethod
    def build(
        cls,
        base: Scenario | str | Path,
        parameters: Sequence[Parameter],
        *,
        mode: str = "grid",
        samples: int | None = None,
        seed: int = 0,
        metrics: Sequence[Mapping[str, Any] | MetricSpec] = (),
        duration: float | None = None,
    ) -> Plan:
        """Check every path against ``base`` (a validated scenario, or a file to validate),
        then make the variants (module docstring)."""
        scenario = base if isinstance(base, Scenario) else check(load(base))
        if not parameters:
            raise UsageError("a sweep needs at least one parameter (--set PATH=VALUES)")
        names = [p.name for p in parameters]
        if len(set(names)) != len(names):
            raise UsageError(
                f"parameters named twice: {sorted({n for n in names if names.count(n) > 1})}"
            )
        data = _base_data(scenario)
        ov.check_paths(data, [(path, p.origin) for p in parameters for path in p.paths])
        specs = [
            m if isinstance(m, MetricSpec) else MetricSpec.model_validate(dict(m)) for m in metrics
        ]
        combos = _combinations(parameters, mode, samples, seed)
        variants = [
            _variant(scenario, data, parameters, f"v{i:03d}", combo)
            for i, combo in enumerate(combos)
        ]
        return cls(scenario, list(parameters), variants, mode, seed, specs, duration)

    def fingerprint(self) -> dict[str, Any]:
        """What identifies the plan (``sweep.json``): a resumed sweep must have the same."""
        return {
            "base": self.base.scenario.name,
            "parameters": [
                {"name": p.name, "paths": list(p.paths), "spacing": p.spacing}
                for p in self.parameters
            ],
            "variants": [
                {
                    "id": v.id,
                    "values": v.values,
                    "sha256": hashlib.sha256((v.text or v.invalid or "").encode()).hexdigest(),
                }
                for v in self.variants
            ],
            "metrics": [m.model_dump(mode="json") for m in self.metrics],
            "duration": self.duration,
        }


def _combinations(
    parameters: Sequence[Parameter], mode: str, samples: int | None, seed: int
) -> list[dict[str, Any]]:
    if mode == "grid":
        if samples is not None:
            raise UsageError("samples is for a random sweep (--random N)")
        grids = [p.grid() for p in parameters]
        out: list[dict[str, Any]] = [{}]
        for p, values in zip(parameters, grids, strict=True):
            out = [{**c, p.name: v} for c in out for v in values]
        return out
    if mode != "random":
        raise UsageError(f"unknown sweep mode '{mode}'; valid: grid, random")
    if samples is None or samples < 1:
        raise UsageError("a random sweep needs samples >= 1 (--random N)")
    rng = np.random.default_rng(seed)
    return [{p.name: p.draw(rng) for p in parameters} for _ in range(samples)]


def _base_data(scenario: Scenario) -> dict[str, Any]:
    """The base's full data (every default spelled out), relative paths made absolute
    against its file's directory, so a variant written anywhere runs the same."""
    data = to_data(scenario)
    src = scenario.source
    base_dir = Path(src.path).parent if src is not None and not src.path.startswith("<") else None
    robot = data.get("robot", {})
    if base_dir is not None:
        if isinstance(robot.get("urdf"), str) and not Path(robot["urdf"]).is_absolute():
            robot["urdf"] = str((base_dir / robot["urdf"]).resolve())
        for k, v in list(robot.get("packages", {}).items()):
            if not Path(v).is_absolute():
                robot["packages"][k] = str((base_dir / v).resolve())
    return data


def _variant(
    base: Scenario,
    data: dict[str, Any],
    parameters: Sequence[Parameter],
    vid: str,
    values: dict[str, Any],
) -> Variant:
    import toml_rs

    from lqpscen.spec.loader import from_document

    items = [ov.Override(path, values[p.name], p.origin) for p in parameters for path in p.paths]
    try:
        new_data, keyed = ov.apply_to_data(data, items)
        text = str(toml_rs.dumps(new_data))
        src = base.source
        name = src.path if src is not None else "<memory>"
        doc = parse(text, name, "toml")
        try:
            scenario = from_document(doc)
            check(scenario)
        except SpecError as exc:
            raise ov.relocate(exc, keyed) from None
    except SpecError as exc:
        return Variant(vid, values, invalid="; ".join(d.message for d in exc.diagnostics))
    return Variant(vid, values, text=text)


def is_sweep_file(path: str | Path) -> bool:
    """Whether ``path`` is a sweep file (a TOML document with a ``[sweep]`` table)."""
    import toml_rs

    p = Path(path)
    if p.suffix.lower() != ".toml":
        return False
    try:
        data = toml_rs.loads(read_text(p))
    except Exception:  # unreadable or malformed: loading it as a scenario says why
        return False
    return isinstance(data, dict) and "sweep" in data and "scenario" not in data


def load_sweep_file(path: str | Path) -> tuple[SweepSpec, list[Parameter], Path]:
    """A sweep file: its ``[sweep]`` table, its parameters (each located at its line) and
    the base scenario's path; a bad file is a located SpecError."""
    name = str(path)
    doc = parse(read_text(path), name, "toml")
    try:
        spec = SweepFile.model_validate(doc.data).sweep
    except ValidationError as exc:
        raise SpecError(_diagnostics(exc, doc)) from None
    params = []
    for pname, p in spec.parameters.items():
        line, col = doc.positions.key(("sweep", "parameters", pname))
        params.append(_from_spec(pname, p, ov.Origin(name, line, col)))
    return spec, params, (Path(name).parent / spec.base)


def _diagnostics(exc: ValidationError, doc: Document) -> list[Diagnostic]:
    out = []
    for err in exc.errors(include_url=False):
        key = tuple(k for k in err["loc"] if isinstance(k, str | int))
        line, col = doc.positions.value(key)
        msg = str(err.get("msg", "")).removeprefix("Value error, ")
        if err["type"] == "extra_forbidden":
            msg = f"unknown key '{key[-1]}'"
        out.append(Diagnostic(doc.path, line, col, f"{dotted(key)}: {msg}", key=dotted(key)))
    return out


def plan_json(plan: Plan) -> str:
    return json.dumps(plan.fingerprint(), indent=2, sort_keys=True) + "\n"
