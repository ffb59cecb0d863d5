"""BT.CPP's vocabulary: node models, port types and values, and how our nodes map onto it.

A BT.CPP node *model* (an entry of ``<TreeNodesModel>``) is its registration ID, its kind
(``Action``, ``Condition``, ``Control``, ``Decorator``, ``SubTree``) and its ports, each with
a direction, a C++ type name, an optional default and a description. :data:`BUILTINS` holds
the models BT.CPP 4.8.2 registers in every factory, read from ``btcpp_builtins.json`` (taken
from behaviortreepy by ``tests/btcpp_oracle.py``, which also checks that it still matches).

Port values are text. Ours are typed (:class:`~consistnav_bt.engine.behaviour.Param`), and convert
both ways with :func:`format_value` and :func:`parse_value`:

=========================  ==========================  ==========================================
our param type             BT.CPP port type            text
=========================  ==========================  ==========================================
``float``                  ``double``                  ``repr`` of the float (``0.28``, ``5.0``)
``int``                    ``int``                     decimal
``bool``                   ``bool``                    ``true`` / ``false``
``str``                    ``std::string``             the string
``list``                   ``std::vector<...>``        items joined by ``;`` (BT.CPP's convention);
                                                       ``json:[...]`` when an item holds ``;``
any value (``object``)     ``BT::AnyTypeAllowed``      a string as it is, anything else ``json:...``
=========================  ==========================  ==========================================

>>> format_value(0.28, Param(float, 0.1, "")), parse_value("0.28", Param(float, 0.1, ""))
('0.28', 0.28)
"""

from __future__ import annotations

import json
import re
from dataclasses import dataclass, field
from functools import lru_cache
from importlib import resources
from typing import Any

from consistnav_bt.engine.behaviour import Param
from consistnav_bt.interop.xmlwriter import Element

#: Node kinds, as BT.CPP names the elements of a ``<TreeNodesModel>``.
KINDS = ("Action", "Condition", "Control", "Decorator", "SubTree")


@dataclass(frozen=True)
class Port:
    """A port of a node model: name, direction (input, output, inout), type, default, text."""

    name: str
    direction: str = "input"
    type: str | None = None
    default: str | None = None
    description: str = ""

    def element(self) -> Element:
        attrs = [("name", self.name)]
        if self.type is not None:
            attrs.append(("type", self.type))
        if self.default is not None:
            attrs.append(("default", self.default))
        return Element(f"{self.direction}_port", attrs, text=self.description or None)


@dataclass(frozen=True)
class Model:
    """A node model: registration ID, kind and ports (in the order they are printed)."""

    id: str
    kind: str
    ports: tuple[Port, ...] = ()
    origin: str = ""            # where it was read (a file:line), for messages

    def port(self, name: str) -> Port | None:
        return next((p for p in self.ports if p.name == name), None)

    @property
    def port_names(self) -> list[str]:
        return [p.name for p in self.ports]

    def element(self) -> Element:
        return Element(self.kind, [("ID", self.id)], [p.element() for p in self.ports])


@lru_cache(maxsize=1)
def builtins() -> dict[str, Model]:
    """BT.CPP 4.8.2's built-in node models by ID (sorted by ID, as BT.CPP prints them)."""
    data = json.loads(resources.files(__package__).joinpath("btcpp_builtins.json").read_text())
    out: dict[str, Model] = {}
    for m in data["models"]:
        ports = tuple(Port(p["name"], p["direction"], p.get("type"), p.get("default"),
                           p.get("description", "")) for p in m["ports"])
        out[m["id"]] = Model(m["id"], m["kind"], ports, origin="BT.CPP 4.8.2")
    return out


# -- how our nodes map onto BT.CPP's ----------------------------------------------------------
#: Our composites: ``(keyword, memory) -> BT.CPP control``.
SEQUENCES = {("sequence", True): "Sequence", ("sequence", False): "ReactiveSequence",
             ("selector", True): "Fallback", ("selector", False): "ReactiveFallback"}
#: The controls of :mod:`consistnav_bt.engine.tree.controls` and their BT.CPP/Nav2 IDs.
CONTROLS = {"sequence_with_memory": "SequenceWithMemory", "pipeline_sequence": "PipelineSequence",
            "recovery": "RecoveryNode", "round_robin": "RoundRobin"}
#: Our decorators and their BT.CPP IDs (built-in, Nav2's, or our own custom decorators).
DECORATORS = {"inverter": "Inverter", "failure_is_success": "ForceSuccess",
              "success_is_failure": "ForceFailure", "success_is_running": "KeepRunningUntilFailure",
              "retry": "RetryUntilSuccessful", "repeat": "Repeat", "timeout": "Timeout",
              "rate_controller": "RateController", "failure_is_running": "FailureIsRunning",
              "running_is_failure": "RunningIsFailure", "running_is_success": "RunningIsSuccess"}
#: ``one_shot`` by policy: on_completion is BT.CPP's RunOnce(then_skip=false).
ONE_SHOT = {"on_completion": "RunOnce", "on_successful_completion": "OneShotOnSuccess"}
#: Leaves that are BT.CPP built-ins.
LEAVES = {"Success": "AlwaysSuccess", "Failure": "AlwaysFailure"}

#: Nav2's controls (IDs), those we implement mapped to our keywords.
NAV2_CONTROLS = {"PipelineSequence": "pipeline_sequence", "RecoveryNode": "recovery",
                 "RoundRobin": "round_robin", "NonblockingSequence": None,
                 "PauseResumeController": None, "PersistentSequence": None}
#: Nav2's decorators; RateController is implemented, the rest become placeholder decorators.
NAV2_DECORATORS = ("RateController", "DistanceController", "SingleTrigger", "GoalUpdater",
                   "SpeedController", "PathLongerOnApproach", "GoalUpdatedController")

#: Models of the nodes our exports use that BT.CPP does not have built in.
CUSTOM: dict[str, Model] = {m.id: m for m in (
    Model("InState", "Condition", (Port("state", "input", "std::string", None,
                                        "the executive state this branch runs in (/exec/state)"),)),
    Model("Transition", "Action", (Port("to", "input", "std::string", None, "the state to enter"),
                                   Port("reason", "input", "std::string", "transition",
                                        "why, as logged in /exec/transitions"))),
    Model("FailureIsRunning", "Decorator"), Model("RunningIsFailure", "Decorator"),
    Model("RunningIsSuccess", "Decorator"),
    Model("OneShotOnSuccess", "Decorator"),
    Model("RateController", "Decorator", (Port("hz", "input", "double", "10.0",
                                               "Rate to throttle an action or a group of actions."),)),
    Model("PipelineSequence", "Control"),
    Model("RecoveryNode", "Control", (Port("number_of_retries", "input", "int", "1", "Number of retries."),)),
    Model("RoundRobin", "Control", (Port("wrap_around", "input", "bool", "false",
                                         "after the last child fails, go on with the first (true) or fail (false)"),)),
)}


# -- types and values ----------------------------------------------------------------------------
_VECTOR = {float: "std::vector<double>", int: "std::vector<int>", str: "std::vector<std::string>",
           None: "std::vector<std::string>"}
_SCALAR = {float: "double", int: "int", bool: "bool", str: "std::string"}


def type_name(spec: Param) -> str:
    """The C++ type name a BT.CPP port of this param would have."""
    if spec.type is list:
        return _VECTOR.get(spec.item, "std::vector<std::string>")
    return _SCALAR.get(spec.type, "BT::AnyTypeAllowed")


def port_of(name: str, spec: Param) -> Port:
    """The input port a leaf param becomes in a model."""
    default = None if spec.default is None else format_value(spec.default, spec)
    text = spec.description
    if spec.choices:
        text += f" (one of {', '.join(str(c) for c in spec.choices)})"
    return Port(name, "input", type_name(spec), default, text)


def format_value(value: Any, spec: Param | None = None) -> str:
    """A value as the text of a port (see the module docstring)."""
    if spec is not None and spec.type not in (bool, int, float, str, list):  # any value
        if isinstance(value, str) and not value.startswith("json:"):
            return value
        return "json:" + json.dumps(value, separators=(",", ":"))
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return repr(value)
    if isinstance(value, int):
        return str(value)
    if isinstance(value, str):
        if spec is not None and spec.type is str:
            return value
        return "json:" + json.dumps(value) if value.startswith("json:") else value
    if isinstance(value, list) and (spec is None or spec.type is list):
        items = [format_value(v) for v in value]
        if items and not any(";" in i or i.startswith("json:") for i in items) and \
                all(isinstance(v, (int, float, str)) and not isinstance(v, bool) for v in value):
            return ";".join(items)
    return "json:" + json.dumps(value, separators=(",", ":"))


_INT = re.compile(r"^-?[0-9]+$")
_UINT = re.compile(r"^[0-9]+$")
_FLOAT = re.compile(r"^-?(?:[0-9]+\.?[0-9]*|\.[0-9]+)(?:[eE][-+]?[0-9]+)?$")
_BOOLS = {"1": True, "true": True, "True": True, "TRUE": True,
          "0": False, "false": False, "False": False, "FALSE": False}
STATUSES = ("SUCCESS", "FAILURE", "RUNNING", "IDLE", "SKIPPED")


def is_blackboard_ref(text: str) -> bool:
    """``{key}`` (BT.CPP: at least three characters, braces at both ends)."""
    return len(text) >= 3 and text[0] == "{" and text[-1] == "}"


def check_port_text(text: str, type_: str | None) -> str | None:
    """Why ``text`` cannot be a value of BT.CPP port type ``type_`` (None if it can).

    Stricter than BT.CPP 4.8.2, which reads the leading digits of ``"3x"`` or ``"2.5"`` as
    an ``int`` (3 and 2): those are refused here.
    """
    if is_blackboard_ref(text) or type_ is None:
        return None
    if type_ in ("int", "long", "int64_t", "int32_t", "short"):
        ok = bool(_INT.match(text))
    elif type_ in ("unsigned int", "unsigned", "uint64_t", "uint32_t", "uint16", "size_t"):
        ok = bool(_UINT.match(text))
    elif type_ in ("double", "float"):
        ok = bool(_FLOAT.match(text))
    elif type_ == "bool":
        ok = text in _BOOLS
    elif type_ == "BT::NodeStatus":
        ok = text in STATUSES
    else:
        return None
    return None if ok else f"{text!r} is not a {type_}"


def parse_value(text: str, spec: Param) -> Any:
    """A port's text as the value of our param ``spec``; raises ValueError saying why not."""
    if text.startswith("json:") and spec.type in (list, object):
        try:
            return json.loads(text[5:])
        except ValueError:
            raise ValueError(f"{text!r} is not json: followed by JSON") from None
    if spec.type is str or spec.type is object:
        return text
    if spec.type is bool:
        if text not in _BOOLS:
            raise ValueError(f"{text!r} is not a bool (true or false)")
        return _BOOLS[text]
    if spec.type is int:
        if not _INT.match(text):
            raise ValueError(f"{text!r} is not an int")
        return int(text)
    if spec.type is float:
        if not _FLOAT.match(text):
            raise ValueError(f"{text!r} is not a number")
        return float(text)
    if spec.type is list:
        if text == "":
            return []
        item = Param(spec.item or str, None, "")
        return [parse_value(part, item) for part in text.split(";")]
    return text


def model_for_leaf(type_name_: str, params: dict[str, Param], kind: str) -> Model:
    """The model of one of our leaf types: its params as input ports."""
    return Model(type_name_, kind, tuple(port_of(k, p) for k, p in params.items()))


@dataclass
class ModelSet:
    """Node models by ID, with the places they were read (models of a file, ``--model``)."""

    models: dict[str, Model] = field(default_factory=dict)

    def add(self, model: Model) -> None:
        old = self.models.get(model.id)
        if old is None:
            self.models[model.id] = model
            return
        names = set(old.port_names)
        extra = tuple(p for p in model.ports if p.name not in names)
        self.models[model.id] = Model(old.id, old.kind, old.ports + extra, old.origin)

    def get(self, id_: str) -> Model | None:
        return self.models.get(id_)
