"""The strict reader of case files: composed YAML nodes to a :class:`~rotorstab.sweep.case.Case`.

:class:`CaseParser` walks the nodes (never a Python object a tag could build: each scalar
is constructed by ``yaml.SafeConstructor``), checks every section and value against
what the model and the Floquet methods allow, and raises
:class:`~rotorstab.sweep.case.CaseError` naming the file, line and key at the first
problem. The nodes themselves (safe tags, bounded aliases, mappings without unknown or
repeated keys) are read by its base, :class:`~rotorstab.sweep.yamlnodes.NodeReader`.
The blade-file and ``expect:`` readers use the same parser for their sections.
"""

from __future__ import annotations

import math
import re
from typing import Any

import numpy as np
import yaml
from yaml.nodes import MappingNode, Node, ScalarNode, SequenceNode

from rotorstab.errors import ConfigError, FloquetInputError
from rotorstab.sweep.case import (
    DEFAULT_METHOD,
    DEFAULT_TOL,
    MAX_POINTS,
    MAX_RANGE_NUM,
    NUMBER_TEXT,
    Case,
    check_method,
    finite_number,
    sanitize_name,
    short_repr,
    tol_value,
)
from rotorstab.sweep.yamlnodes import NodeReader

__all__ = ["CaseParser"]

_TOP_KEYS = ("name", "blade", "parameters", "solver", "output", "expect")
_SOLVER_KEYS = ("method", "tol", "options", "full_mbc")
_OUTPUT_KEYS = ("dir", "refine", "resolution", "plane", "limits", "map")  # map: blade cases
_RANGE_KEYS = ("start", "stop", "num")


def _model():
    # Imported lazily so that a broken model shows up as a clear error at use.
    import rotorstab.model as model

    return model


def _jsonable(value: Any) -> Any:
    """Option values: number-like strings become floats; only JSON types are kept."""
    if isinstance(value, str):
        if NUMBER_TEXT.match(value.strip()) and any(c in value for c in "eE."):
            number = finite_number(value)
            if number is None:
                raise TypeError(f"{value!r} is not a finite number")
            return number
        return value
    if value is None or isinstance(value, bool | int):
        return value
    if isinstance(value, float):
        if not math.isfinite(value):
            raise TypeError("non-finite number")
        return value
    if isinstance(value, list):
        return [_jsonable(v) for v in value]
    if isinstance(value, dict):
        return {str(k): _jsonable(v) for k, v in value.items()}
    raise TypeError(f"{type(value).__name__} value")


class CaseParser(NodeReader):
    """Walks the composed YAML nodes, so every error knows its line."""

    def __init__(self, source: str) -> None:
        super().__init__(source)
        self.option_lines: dict[str, int] = {}

    # ------------------------------------------------------------------ the case
    def case(self, text: str, default_name: str) -> Case:
        """The :class:`~rotorstab.sweep.case.Case` of a case file's text."""
        root = self.compose(text)
        if root is None:
            self.fail(None, None, "empty case file", f"a mapping with keys {', '.join(_TOP_KEYS)}")
        top = self.mapping(root, "", _TOP_KEYS)

        name = default_name
        if "name" in top:
            vnode = top["name"][1]
            self.check_tag(vnode, "name")
            if not isinstance(vnode, ScalarNode) or vnode.tag.endswith(":null"):
                self.fail(vnode, "name", "expected a word", "letters, digits, '.', '_', '-'")
            self.scalar(vnode, "name")  # refuses unsafe tags
            # The raw text, so that "000" stays "000" rather than becoming 0.
            name = str(vnode.value)

        from rotorstab.sweep.blade_case import resolve_blade  # blade: and parameters.rpm

        parameters, blade = resolve_blade(self, top, self.parameters(top.get("parameters")))
        points = math.prod(len(v) for v in parameters.values())
        if points > MAX_POINTS:
            self.fail(
                top["parameters"][1],
                "parameters",
                f"the grid has {points:.3g} points",
                f"at most {MAX_POINTS:.0e} points; split the sweep into several cases",
            )
        method, tol, options, full_mbc = self.solver(top.get("solver"))

        output_dir = None
        if "output" in top:
            out = self.mapping(top["output"][1], "output", _OUTPUT_KEYS)
            if "dir" in out:
                vnode = out["dir"][1]
                value = self.scalar(vnode, "output.dir")
                if (
                    not isinstance(value, str | int | float)
                    or isinstance(value, bool)
                    or not str(vnode.value).strip()
                    or "\x00" in str(vnode.value)
                ):
                    self.fail(
                        vnode, "output.dir", f"{value!r} is not a folder path", "a folder path"
                    )
                output_dir = str(vnode.value)
            extra = self.output_options(out, parameters)
        else:
            extra = {}

        from rotorstab.sweep.expect import parse_expect  # the `expect:` section

        expect = parse_expect(self, top["expect"], parameters) if "expect" in top else None
        return Case(
            expect=expect,
            blade=blade,
            name=sanitize_name(name),
            source=self.source,
            parameters=parameters,
            method=method,
            tol=tol,
            options=options,
            output_dir=output_dir,
            full_mbc=full_mbc,
            **extra,
            option_lines=self.option_lines,
        )

    def output_options(self, out: dict, parameters: dict[str, tuple]) -> dict[str, Any]:
        """``output.refine``, ``resolution``, ``plane`` and ``limits``, checked."""
        extra: dict[str, Any] = {}
        if "refine" in out:
            vnode = out["refine"][1]
            value = self.scalar(vnode, "output.refine")
            # YAML 1.1 reads a bare off/on as a boolean.
            value = (
                {False: "off", True: "auto"}.get(value, value) if isinstance(value, bool) else value
            )
            if value not in ("auto", "off"):
                self.fail(
                    vnode, "output.refine", f"{value!r} is not a refinement mode", "auto, off"
                )
            extra["refine"] = value
        if "resolution" in out:
            vnode = out["resolution"][1]
            value = finite_number(self.scalar(vnode, "output.resolution"))
            if value is None or not 1e-6 <= value <= 0.5:
                self.fail(vnode, "output.resolution", f"{vnode.value!r} is not a resolution",
                          "a number from 1e-6 to 0.5 (a fraction of each axis range)")  # fmt: skip
            extra["resolution"] = float(value)
        swept = [k for k, v in parameters.items() if len(v) > 1]
        specs = _model().PARAMETERS
        continuous = [k for k in parameters if k in specs and specs[k].kind == "float"]
        if "plane" in out:
            vnode = out["plane"][1]
            value = self.construct(vnode, "output.plane")
            if not (isinstance(value, list) and len(value) == 2 and len(set(map(str, value))) == 2):
                self.fail(vnode, "output.plane", f"{value!r} is not two keys",
                          "[x, y], two different swept continuous keys")  # fmt: skip
            for key in value:
                if key not in continuous:
                    self.fail(vnode, "output.plane", f"{key!r} is not a continuous parameter",
                              ", ".join(continuous))  # fmt: skip
                if key not in swept:
                    allowed = "keys with two or more values: " + (", ".join(swept) or "none")
                    self.fail(vnode, "output.plane", f"{key!r} is not swept", allowed)
            extra["plane"] = (str(value[0]), str(value[1]))
        if "limits" in out:
            vnode = out["limits"][1]
            limits = {}
            for name, (_, lnode) in self.mapping(vnode, "output.limits", tuple(continuous)).items():
                value = self.construct(lnode, f"output.limits.{name}")
                pair = [finite_number(v) for v in value] if isinstance(value, list) else []
                if len(pair) != 2 or None in pair or not pair[0] < pair[1]:
                    self.fail(lnode, f"output.limits.{name}", f"{value!r} is not an axis range",
                              "[low, high] with low < high")  # fmt: skip
                limits[name] = (float(pair[0]), float(pair[1]))
            extra["limits"] = limits
        return extra

    def solver(self, entry: tuple[Node, Node] | None) -> tuple[str, float, dict, bool]:
        """``(method, tol, options, full_mbc)`` of the ``solver:`` section (or the defaults)."""
        method, tol, options, full_mbc = DEFAULT_METHOD, DEFAULT_TOL, {}, False
        if entry is None:
            self.check_options(method, options, None)
            return method, tol, options, full_mbc
        sol = self.mapping(entry[1], "solver", _SOLVER_KEYS)
        if "method" in sol:
            vnode = sol["method"][1]
            method = self.scalar(vnode, "solver.method")
            if not isinstance(method, str):
                self.fail(
                    vnode,
                    "solver.method",
                    f"{method!r} is not a method name",
                    ", ".join(_methods()),
                )
            check_method(method, self.source, vnode, "solver.method")
        if "tol" in sol:
            vnode = sol["tol"][1]
            tol = tol_value(self.scalar(vnode, "solver.tol"), self.source, vnode, "solver.tol")
        if "full_mbc" in sol:
            vnode = sol["full_mbc"][1]
            full_mbc = self.scalar(vnode, "solver.full_mbc")
            if not isinstance(full_mbc, bool):
                self.fail(
                    vnode, "solver.full_mbc", f"{full_mbc!r} is not a boolean", "true or false"
                )
        onode = None
        if "options" in sol:
            onode = sol["options"][1]
            self.mapping(onode, "solver.options", None)  # a mapping, with named keys
            raw = self.construct(onode, "solver.options") or {}
            try:
                options = _jsonable(raw)
            except TypeError as exc:
                self.fail(
                    onode,
                    "solver.options",
                    f"unsupported value ({exc})",
                    "numbers, strings, booleans, lists",
                )
        self.check_options(method, options, onode)
        self.option_lines = (
            {str(k.value): k.start_mark.line + 1 for k, _ in onode.value}
            if isinstance(onode, MappingNode)
            else {}
        )
        return method, tol, options, full_mbc

    def check_options(self, method: str, options: dict, node: Node | None) -> None:
        """Each option by itself, named ``solver.options.<key>`` at its own line."""
        from rotorstab.floquet import METHODS

        cls = METHODS[method]
        nodes = {}
        if isinstance(node, yaml.MappingNode):
            nodes = {str(k.value): (k, v) for k, v in node.value}
        for key, value in options.items():
            knode, vnode = nodes.get(key, (node, node))
            if key not in cls.options:
                valid = ", ".join(sorted(cls.options)) or "none"
                self.fail(
                    knode, f"solver.options.{key}", f"{method!r} has no such option",
                    f"options of {method!r}: {valid}",
                )  # fmt: skip
            try:
                cls(**{key: value})
            except (FloquetInputError, TypeError, ValueError):
                self.fail(
                    vnode, f"solver.options.{key}", f"{short_repr(value)} is not allowed",
                    cls.option_allowed.get(key, f"see the {method!r} docstring"),
                )  # fmt: skip
        try:
            cls(**options)  # together (no method couples its options today)
        except (FloquetInputError, TypeError, ValueError) as exc:
            self.fail(node, "solver.options", str(exc), None)

    # ------------------------------------------------------------------ parameters
    def parameters(self, entry: tuple[Node, Node] | None) -> dict[str, tuple]:
        """Every model parameter's values (a tuple each; defaults for keys left out)."""
        model = _model()
        table = model.PARAMETERS
        # rpm: only with blade: (rotorstab.sweep.blade_case, checked by the caller).
        allowed = (*table, "rpm")
        given = {} if entry is None else self.mapping(entry[1], "parameters", allowed)
        out: dict[str, tuple] = {}
        for key, spec in table.items():
            if key not in given:
                default = spec.default  # None: an optional key (a control) left out
                out[key] = (
                    default
                    if default is None
                    else self.validate(key, default, None, f"parameters.{key}"),
                )
                continue
            vnode = given[key][1]
            where = f"parameters.{key}"
            if isinstance(vnode, MappingNode):
                values = self.range(key, spec, vnode, where)
            elif isinstance(vnode, SequenceNode):
                self.check_tag(vnode, where)
                if not vnode.value:
                    self.fail(vnode, where, "empty list", f"one or more values: {spec.allowed}")
                values = [self.validate(key, self.scalar(n, where), n, where) for n in vnode.value]
            else:
                values = [self.validate(key, self.scalar(vnode, where), vnode, where)]
            if len(set(values)) != len(values):
                self.fail(vnode, where, "values repeat", "distinct values")
            out[key] = tuple(values)
        self.check_trim_keys(given, out)
        return out

    def check_trim_keys(self, given: dict, out: dict[str, tuple]) -> None:
        """Keys that contradict the trim: ct_sigma with trim fixed, controls without."""
        trims = set(out["trim"])
        controls = [k for k in _model().CONTROLS if k in given]
        inputs = "theta0, theta1c, theta1s with trim: fixed; ct_sigma with a moment trim"
        if "fixed" in trims and "ct_sigma" in given:
            problem = "ct_sigma is an output with parameters.trim: fixed (the controls set it)"
            self.fail(given["ct_sigma"][0], "parameters.ct_sigma", problem, inputs)
        if controls and trims != {"fixed"}:
            key = controls[0]
            problem = f"{key} is a control, given only with parameters.trim: fixed"
            self.fail(given[key][0], f"parameters.{key}", problem, inputs)
        if "fixed" in trims and "theta0" not in given:
            node = given["trim"][0] if "trim" in given else None
            problem = "trim: fixed needs parameters.theta0 (the collective pitch, rad)"
            self.fail(node, "parameters.trim", problem, inputs)

    def range(self, key: str, spec: Any, node: MappingNode, where: str) -> list:
        """The values of a ``{start, stop, num}`` range (both ends included)."""
        if spec.kind == "choice":
            self.fail(
                node,
                where,
                "a range is not possible for a choice",
                f"a value or a list of: {spec.allowed}",
            )
        fields = self.mapping(node, where, _RANGE_KEYS)
        for name in _RANGE_KEYS:
            if name not in fields:
                self.fail(
                    node,
                    f"{where}.{name}",
                    "missing from the range",
                    "a range {start: <number>, stop: <number>, num: <integer ≥ 1>}",
                )
        ends = []
        for name in ("start", "stop"):
            vnode = fields[name][1]
            raw = self.scalar(vnode, f"{where}.{name}")
            value = finite_number(raw)
            if value is None:
                self.fail(vnode, f"{where}.{name}", f"{raw!r} is not a finite number", spec.allowed)
            ends.append(value)
        nnode = fields["num"][1]
        raw = self.scalar(nnode, f"{where}.num")
        num = raw
        if isinstance(raw, str) and re.fullmatch(r"\+?[0-9]+", raw.strip()):
            num = int(raw.strip())
        elif isinstance(raw, float) and raw.is_integer() and 1 <= raw <= MAX_RANGE_NUM:
            num = int(raw)  # 26.0, as blades: 3.0 is 3
        if isinstance(num, bool) or not isinstance(num, int) or not 1 <= num <= MAX_RANGE_NUM:
            self.fail(
                nnode,
                f"{where}.num",
                f"{raw!r} is not a valid number of values",
                f"an integer from 1 to {MAX_RANGE_NUM}",
            )
        grid = np.linspace(ends[0], ends[1], num)
        # 15 significant digits: 1.0 + 0.02 * k prints as 1.02, not 1.0200000000000002.
        values = [float(f"{v:.15g}") for v in grid]
        values[0] = ends[0]  # the ends exactly as written
        if num > 1:
            values[-1] = ends[1]
        out = []
        for v in values:
            if spec.kind == "int":
                if v != round(v):
                    self.fail(
                        node,
                        where,
                        f"the range gives the non-integer value {v!r}",
                        f"a range of integers: {spec.allowed}",
                    )
                v = round(v)
            out.append(self.validate(key, v, node, where))
        return out

    def validate(self, key: str, raw: Any, node: Node | None, where: str) -> Any:
        """One parameter value, converted to its kind and checked by the model."""
        model = _model()
        spec = model.PARAMETERS[key]
        value: Any
        if spec.kind == "float":
            value = finite_number(raw)
            if value is None:
                self.fail(node, where, f"{raw!r} is not a finite number", spec.allowed)
        elif spec.kind == "int":
            number = finite_number(raw)
            if number is None or number != round(number):
                self.fail(node, where, f"{raw!r} is not an integer", spec.allowed)
            if abs(number) > 2**53:  # beyond exact integers; keeps the message short
                self.fail(node, where, f"{raw!r} is out of range", spec.allowed)
            value = round(number)
        else:
            if not isinstance(raw, str):
                self.fail(node, where, f"{raw!r} is not one of the choices", spec.allowed)
            value = raw
        try:
            checked = model.RotorParameters(**{key: value}, **model.context_for(key, value))
        except (ConfigError, TypeError, ValueError) as exc:
            # The model says "<key> = <value> is out of range: allowed <rule>"; keep
            # the first part and give the rule in this module's "; allowed:" form.
            problem = re.sub(r" is not allowed: .*$", " is not allowed", str(exc))
            problem = re.split(r"[:;] allowed:? ", problem)[0]
            self.fail(node, where, problem, spec.allowed)
        # The model may normalize (e.g. int → float); keep what it stores.
        return getattr(checked, key, value)


def _methods() -> list[str]:
    from rotorstab.floquet import METHODS

    return list(METHODS)
