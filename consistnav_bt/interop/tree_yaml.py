"""Tree YAML as the importer writes it: block style, leaf params in flow style.

:func:`dump` writes a tree document built of plain dicts and lists; a :class:`FlowMap`
(a leaf's params) is written on one line, a :class:`Ref` as ``$name`` (a reference to a tree
param), and any other string starting with ``$`` as ``$$...`` (the format's escape), so a
BT.CPP value such as ``$5`` stays a string. :func:`snake` turns BT.CPP IDs into our names.

>>> print(dump({"root": {"sequence": [FlowMap({"TickCounter": FlowMap({"duration": Ref("n")})}), "$x"]}}), end="")
root:
  sequence:
  - {TickCounter: {duration: $n}}
  - $$x
"""

from __future__ import annotations

import re

import yaml


class Ref(str):
    """A reference to a tree param: written ``$name``."""


class FlowMap(dict):
    """A mapping written in flow style (a leaf's params)."""


def snake(name: str) -> str:
    """A BT.CPP ID as one of our tree names (``NavigateToPose`` -> ``navigate_to_pose``)."""
    s = re.sub(r"(?<=[a-z0-9])(?=[A-Z])|(?<=[A-Z])(?=[A-Z][a-z])", "_", name).lower()
    s = re.sub(r"[^a-z0-9]+", "_", s).strip("_")
    return s if s and s[0].isalpha() else f"t_{s}" if s else "tree"


class _Dumper(yaml.SafeDumper):
    pass


def _str(dumper, s: str):
    if isinstance(s, Ref):
        return dumper.represent_scalar("tag:yaml.org,2002:str", "$" + str(s))
    return dumper.represent_str("$" + s if s.startswith("$") else s)


_Dumper.add_representer(str, _str)
_Dumper.add_representer(Ref, _str)
_Dumper.add_representer(FlowMap, lambda d, m: d.represent_mapping("tag:yaml.org,2002:map", m.items(),
                                                                   flow_style=True))
_Dumper.add_representer(dict, lambda d, m: d.represent_mapping("tag:yaml.org,2002:map", m.items()))


def dump(doc: dict) -> str:
    """Tree YAML text: block style, leaf params in flow style, ``$`` escaped as ``$$``."""
    return yaml.dump(doc, Dumper=_Dumper, sort_keys=False, default_flow_style=False,
                     allow_unicode=True, width=120)
