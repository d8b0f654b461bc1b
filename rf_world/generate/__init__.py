"""`rf-world generate`: office, hospital and warehouse buildings as mission files, from a seed.

`generate(kind, seed)` draws one building (pure); `write_buildings` writes missions and PNGs.
"""

from rf_world.generate.generator import KINDS, Generated, GenerateError, generate, write_buildings

__all__ = ["KINDS", "GenerateError", "Generated", "generate", "write_buildings"]
