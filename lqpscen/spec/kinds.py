"""The registry of task kinds (and of constraint kinds, :class:`ConstraintKind`, the
same way): the one list that the language, the semantic checker, the compiler,
``lqpscen schema`` and the language docs read.

A kind is one module (``lqpscen/tasks/com.py`` is the simplest) holding everything
about it and registering it when imported::

    class ComSpec(TaskSpec):                      # the language model, with its kind literal
        kind: Literal["com"] = Field(default="com", description="task kind")
        position: PositionRef | None = ...

    class ComTask(Task): ...                      # the runtime task (error, Jacobian, drift)

    def _build(name, spec, ctx): ...              # spec + robot -> task object

    register_task_kind(TaskKind(
        name="com", spec=ComSpec, build=_build,
        targets={"position": "position"},          # fields events may retarget, by value kind
        retarget=_retarget,
    ))

The scenario's ``tasks`` table is a discriminated union on ``kind`` over the
registered specs; :func:`ensure_language` completes the :class:`Scenario` model once
every kind is known (the loader and the schema call it).

Where kinds come from: the built-in ones live in the modules of the packages of
:data:`BUILTIN_KIND_PACKAGES`, every one of which is imported on first use (so a new
kind is its module alone: no import line to add anywhere); other installed packages add theirs through the entry-point
group ``lqpscen.kinds`` (an entry is a module that registers its kinds when imported).
This is a plugin mechanism: no module of the language layer imports a kind by name in
code, so the layering of ``docs/architecture.md`` (the language below the tasks) holds.
"""

from __future__ import annotations

import importlib
import pkgutil
import threading
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Annotated, Any, Literal, Protocol, Union

from pydantic import Discriminator, Tag

from lqpscen.errors import CompileError, LqpscenError, unknown_name
from lqpscen.spec.plugins import import_plugins

if TYPE_CHECKING:
    from lqpscen.spec.models import TaskSpec
    from lqpscen.spec.source import Key

#: Packages whose import registers the built-in kinds.
BUILTIN_KIND_PACKAGES: tuple[str, ...] = ("lqpscen.tasks", "lqpscen.walk", "lqpscen.constraints")
#: Entry-point group through which other packages add kinds.
ENTRY_POINT_GROUP = "lqpscen.kinds"
#: Value kinds a retargetable field may have: the reference forms of the language
#: (:data:`lqpscen.spec.models.REFERENCE_UNIONS`).
VALUE_KINDS: tuple[str, ...] = ("position", "orientation", "joint", "posture", "scalar")


class Checks(Protocol):
    """What a kind's semantic check may use (``lqpscen.spec.semantic``'s checker).

    ``key`` arguments are key paths of the document (``("tasks", "reach", "frame")``);
    every method that checks a name reports a located error itself and returns whether
    the name was valid."""

    @property
    def scenario(self) -> Any: ...

    def err(self, key: Key, message: str, at_key: bool = False) -> None: ...
    def joint(self, key: Key, name: str) -> bool: ...
    def frame(self, key: Key, name: str) -> bool: ...
    def contact(self, key: Key, name: str) -> bool: ...
    def time(self, key: Key, t: float, what: str = "fires") -> None: ...
    def activation_time(self, task: str) -> float | None: ...


@dataclass(frozen=True)
class TaskKind:
    """One kind of task: the language model and what turns it into a runtime object.

    - ``name``: the value of ``kind`` in the language (the spec's literal);
    - ``spec``: its pydantic model, derived from :class:`lqpscen.spec.models.TaskSpec`;
    - ``build(name, spec, ctx) -> task``: the runtime task
      (:class:`lqpscen.tasks.Task`) or behaviour (:class:`lqpscen.tasks.Behaviour`)
      from a validated spec and the compile context (:class:`lqpscen.tasks.BuildContext`);
    - ``check(spec, key, checks)``: semantic checks beyond structure (names on the
      robot, contacts) — the references of ``targets`` are checked for every kind;
    - ``targets``: the reference fields events may retarget (``set_target``), each with
      its value kind (one of :data:`VALUE_KINDS`);
    - ``retarget(task, refs, ctx, t)``: apply new references (validated specs by field)
      to a task built by ``build``, starting at time ``t``;
    - ``continues``: the target fields whose retarget honours a trajectory's
      ``start = "reference"`` (it continues the reference it replaces,
      ``BuildContext.continue_reference``);
    - ``levels(spec)``: the priority levels the kind uses besides ``level``, as
      (key path below the task, level) — a behaviour's own tasks (the walk's swing feet);
    - ``unit(spec)``: the unit of the task's error (err_p) for reports such as
      ``lqpscen explain --task`` (``"m"``, ``"rad"``), ``""`` when its rows mix units or
      it has no position error.
    """

    name: str
    spec: type[TaskSpec]
    build: Callable[[str, Any, Any], Any]
    check: Callable[[Any, Key, Checks], None] | None = None
    targets: Mapping[str, str] = field(default_factory=dict)
    retarget: Callable[[Any, Mapping[str, Any], Any, float], None] | None = None
    continues: frozenset[str] = frozenset()
    levels: Callable[[Any], Iterable[tuple[Key, int]]] | None = None
    unit: Callable[[Any], str] | None = None

    def __post_init__(self) -> None:
        literal = self.spec.model_fields.get("kind")
        if literal is None or literal.default != self.name:
            raise LqpscenError(
                f"task kind '{self.name}': its spec {self.spec.__name__} needs "
                f"kind: Literal['{self.name}'] = '{self.name}'"
            )
        for fname, value_kind in self.targets.items():
            if fname not in self.spec.model_fields:
                raise LqpscenError(
                    f"task kind '{self.name}': target '{fname}' is not a field of "
                    f"{self.spec.__name__}"
                )
            if value_kind not in VALUE_KINDS:
                raise LqpscenError(
                    unknown_name(f"value kind of target '{fname}'", value_kind, VALUE_KINDS)
                )
        for fname in self.continues:
            if fname not in self.targets:
                raise LqpscenError(
                    f"task kind '{self.name}': continued target '{fname}' is not one of its "
                    f"targets ({', '.join(self.targets) or 'none'})"
                )
        if self.targets and self.retarget is None:
            raise LqpscenError(f"task kind '{self.name}': targets given without a retarget")

    @property
    def summary(self) -> str:
        """The first line of the spec's docstring (the language docs' list of kinds)."""
        return (self.spec.__doc__ or "").strip().splitlines()[0] if self.spec.__doc__ else ""

    def task_levels(self, spec: Any) -> list[tuple[Key, int]]:
        """Every (key path below the task, level) this task uses, its own first."""
        out: list[tuple[Key, int]] = [(("level",), int(spec.level))]
        if self.levels is not None:
            out += [(k, int(lv)) for k, lv in self.levels(spec)]
        return out


@dataclass(frozen=True)
class ConstraintKind:
    """One kind of constraint the scenario's ``[constraints.<name>]`` table may add to
    every QP (``kind = "<name>"``), beside the physical ones of the robot, contacts and
    grasps: ``spec`` its pydantic model (derived from
    :class:`lqpscen.spec.models.ConstraintSpec`), ``build(name, spec, ctx)`` the
    :class:`lqpscen.constraints.ConstraintTerm` from a validated spec and the compile
    context (:class:`lqpscen.constraints.ConstraintContext`), ``check(spec, key,
    checks)`` its semantic checks."""

    name: str
    spec: type[Any]
    build: Callable[[str, Any, Any], Any]
    check: Callable[[Any, Key, Checks], None] | None = None

    def __post_init__(self) -> None:
        literal = self.spec.model_fields.get("kind")
        if literal is None or literal.default != self.name:
            raise LqpscenError(
                f"constraint kind '{self.name}': its spec {self.spec.__name__} needs "
                f"kind: Literal['{self.name}'] = '{self.name}'"
            )

    @property
    def summary(self) -> str:
        """The first line of the spec's docstring."""
        return (self.spec.__doc__ or "").strip().splitlines()[0] if self.spec.__doc__ else ""


_KINDS: dict[str, TaskKind] = {}
_CONSTRAINTS: dict[str, ConstraintKind] = {}
_lock = threading.RLock()
_loaded = False
_language_ready = False


def _register(registry: dict[str, Any], what: str, kind: Any) -> None:
    """Add ``kind`` to ``registry`` (once per name); ``what`` names the registry in errors."""
    global _language_ready
    with _lock:
        old = registry.get(kind.name)
        if old is not None and old is not kind:
            raise LqpscenError(
                f"{what} '{kind.name}' is registered twice "
                f"({old.spec.__module__} and {kind.spec.__module__})"
            )
        registry[kind.name] = kind
        _language_ready = False  # a kind added late: the next load rebuilds the union


def _lookup(what: str, name: str, kinds: Mapping[str, Any]) -> Any:
    """``kinds[name]``; an unknown name is a :class:`CompileError` listing the valid."""
    if name not in kinds:
        raise CompileError(
            f"{unknown_name(what, name, kinds)}; valid: {', '.join(kinds) or 'none'}"
        )
    return kinds[name]


def _tag(registry: Mapping[str, Any], value: Any) -> str | None:
    """A union's discriminator: ``kind=<name>`` for a kind of ``registry``."""
    kind = value.get("kind") if isinstance(value, dict) else getattr(value, "kind", None)
    return f"kind={kind}" if isinstance(kind, str) and kind in registry else None


def _union(kinds: Mapping[str, Any], tag: Callable[[Any], str | None]) -> Any:
    """The discriminated union of the specs of ``kinds``, tagged by ``tag``."""
    members = tuple(Annotated[k.spec, Tag(f"kind={k.name}")] for k in kinds.values())
    return Annotated[Union[members], Discriminator(tag)]  # type: ignore[valid-type]  # noqa: UP007


def register_task_kind(kind: TaskKind) -> TaskKind:
    """Add ``kind`` to the registry (once per name); returns it."""
    _register(_KINDS, "task kind", kind)
    return kind


def register_constraint_kind(kind: ConstraintKind) -> ConstraintKind:
    """Add a constraint ``kind`` to the registry (once per name); returns it."""
    _register(_CONSTRAINTS, "constraint kind", kind)
    return kind


def constraint_kinds() -> Mapping[str, ConstraintKind]:
    """Every registered constraint kind by name, in alphabetical order."""
    _load()
    return {name: _CONSTRAINTS[name] for name in sorted(_CONSTRAINTS)}


def constraint_kind(name: str) -> ConstraintKind:
    """The constraint kind called ``name``; an unknown one is a :class:`CompileError`."""
    kind: ConstraintKind = _lookup("constraint kind", name, constraint_kinds())
    return kind


def constraint_tag(value: Any) -> str | None:
    """The discriminator of the constraint union: ``kind=<name>`` for a registered kind."""
    return _tag(_CONSTRAINTS, value)


def constraint_union() -> Any:
    """The discriminated union of every registered constraint kind's spec."""
    kinds = constraint_kinds()
    if not kinds:  # pragma: no cover - the built-in kinds always exist
        from lqpscen.spec.models import ConstraintSpec

        return ConstraintSpec
    return _union(kinds, constraint_tag)


def _load() -> None:
    global _loaded
    with _lock:
        if _loaded:
            return
        _loaded = True  # set first: kind modules import the language while they load
        import_plugins(BUILTIN_KIND_PACKAGES, ENTRY_POINT_GROUP)
        for package in BUILTIN_KIND_PACKAGES:
            _import_submodules(package)


def _import_submodules(package: str) -> None:
    """Import every module of ``package`` (its kind modules register themselves)."""
    root = importlib.import_module(package)
    for info in pkgutil.iter_modules(getattr(root, "__path__", ())):
        if not info.name.startswith("_"):
            importlib.import_module(f"{package}.{info.name}")


def task_kinds() -> Mapping[str, TaskKind]:
    """Every registered kind by name, in alphabetical order (whatever the import order)."""
    _load()
    return {name: _KINDS[name] for name in sorted(_KINDS)}


def task_kind(name: str) -> TaskKind:
    """The kind called ``name``; an unknown one is a :class:`CompileError` listing the valid."""
    kind: TaskKind = _lookup("task kind", name, task_kinds())
    return kind


def task_tag(value: Any) -> str | None:
    """The discriminator of the task union: ``kind=<name>`` for a registered kind."""
    return _tag(_KINDS, value)


def task_union() -> Any:
    """The discriminated union of every registered kind's spec."""
    return _union(task_kinds(), task_tag)


def ensure_language() -> None:
    """Load every kind and complete the :class:`Scenario` model with their union (once)."""
    global _language_ready
    with _lock:
        if _language_ready:
            return
        from lqpscen.spec import models
        from lqpscen.spec.robots import robot_models

        if not models.RobotSpec.__pydantic_complete__:
            names = Literal[tuple(robot_models())]  # type: ignore[valid-type]
            models.RobotSpec.model_rebuild(force=True, _types_namespace={"RobotModelName": names})
        union = task_union()
        models.Scenario.model_rebuild(
            force=True,
            _types_namespace={"TaskSpecUnion": union, "ConstraintSpecUnion": constraint_union()},
        )
        _language_ready = True


__all__ = [
    "BUILTIN_KIND_PACKAGES",
    "ConstraintKind",
    "constraint_kind",
    "constraint_kinds",
    "constraint_tag",
    "constraint_union",
    "register_constraint_kind",
    "ENTRY_POINT_GROUP",
    "VALUE_KINDS",
    "Checks",
    "TaskKind",
    "ensure_language",
    "register_task_kind",
    "task_kind",
    "task_kinds",
    "task_tag",
    "task_union",
]
