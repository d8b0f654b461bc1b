"""Reading mission YAML with YAML 1.2 floats: `2.4e9` is a number, not a string.

PyYAML implements YAML 1.1, whose float pattern needs a dot and a signed exponent (`2.4e+9`);
mission files write frequencies as `2.4e9`, which YAML 1.2 (and every reader of it) takes as a
float. `Yaml12Loader` is PyYAML's SafeLoader with that one rule added; every reader of mission
files uses it, so the simulated world and the flight read the same numbers.
"""

from __future__ import annotations

import re
from typing import Any

import yaml

__all__ = ["FLOAT_PATTERN", "Yaml12Loader", "load_yaml"]

FLOAT_PATTERN = re.compile(r"^[-+]?(?:\d+\.?\d*|\.\d+)[eE][-+]?\d+$")
"""Exponent floats YAML 1.2 reads as numbers and YAML 1.1 (PyYAML) as strings."""


class Yaml12Loader(yaml.SafeLoader):
    """SafeLoader with YAML 1.2 exponent floats (`2.4e9`)."""


Yaml12Loader.add_implicit_resolver("tag:yaml.org,2002:float", FLOAT_PATTERN,
                                   list("-+0123456789."))


def load_yaml(text: str) -> Any:
    """Parse `text` with `Yaml12Loader`; raises `yaml.YAMLError` on bad YAML."""
    return yaml.load(text, Loader=Yaml12Loader)  # noqa: S506 - a SafeLoader subclass
