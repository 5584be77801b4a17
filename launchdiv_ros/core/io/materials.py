"""The elastic moduli of airframe materials, by name: what an import needs beside the density.

OpenRocket stores a material as a name and a density (kg/m³); the bending stiffness EI of a
shell needs its elastic modulus E (Pa) too. The default table is the package's
``data/materials.yaml`` (each entry states where its number comes from); a table given by the
user has the same layout and its entries replace or add to the defaults. Names match case- and
spacing-insensitively, aliases included.
"""

from __future__ import annotations

import difflib
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

from launchdiv_ros.core import limits
from launchdiv_ros.core.errors import ConfigError, InputError, printable
from launchdiv_ros.core.io.yaml_vehicle import parse_yaml_text, read_vehicle_text

DEFAULT_TABLE = Path(__file__).resolve().parent.parent.parent / "data" / "materials.yaml"


@dataclass(frozen=True)
class Material:
    """One table entry: ``name``, ``elastic_modulus_Pa`` E (Pa, along a tube's axis), where the
    number comes from (``source``), the ``aliases`` it is also found by and the ``table`` file
    it was read from."""

    name: str
    elastic_modulus_Pa: float  # noqa: N815 (the unit in the name, as the file spells it)
    source: str = ""
    aliases: tuple[str, ...] = ()
    table: str = ""


def _key(name: str) -> str:
    return " ".join(str(name).lower().split())


@dataclass(frozen=True)
class MaterialTable:
    """Materials by normalised name or alias (see :func:`load_materials`)."""

    entries: tuple[Material, ...]

    def _index(self) -> dict[str, Material]:
        index: dict[str, Material] = {}
        for material in self.entries:  # later entries (a user's table) win
            for name in (material.name, *material.aliases):
                index[_key(name)] = material
        return index

    def find(self, name: str) -> Material | None:
        """The entry named ``name`` (or aliased so), None when there is none."""
        return self._index().get(_key(name))

    def modulus(self, name: str, where: str) -> Material:
        """The entry for ``name``; InputError naming ``where`` (the component that needs it),
        the nearest names and how to add one, when the table has none."""
        found = self.find(name)
        if found is not None:
            return found
        names = sorted({m.name for m in self.entries})
        near = difflib.get_close_matches(_key(name), [_key(n) for n in names], n=3, cutoff=0.5)
        shown = {_key(n): n for n in names}
        hint = (f"; nearest: {', '.join(shown[n] for n in near)}" if near else "")
        raise InputError(f"{where}: material {printable(repr(name), 60)} has no elastic "
                         f"modulus in the materials table{hint}; add it with --materials FILE "
                         "(docs/vehicle-config.md)")

    def merged(self, other: MaterialTable) -> MaterialTable:
        """This table with ``other``'s entries added after it (they win on a shared name)."""
        return MaterialTable(self.entries + other.entries)


def _entry(raw: object, index: int, table: str) -> Material:
    where = f"materials[{index}]"
    if not isinstance(raw, Mapping):
        raise ConfigError(where, raw, "must be a mapping with name and elastic_modulus_Pa")
    allowed = {"name", "aliases", "elastic_modulus_Pa", "source"}
    for key in raw:
        if key not in allowed:
            raise ConfigError(f"{where}.{key}", "<unknown key>",
                              f"not a valid field; valid: {', '.join(sorted(allowed))}")
    name = raw.get("name")
    if not isinstance(name, str) or not name.strip():
        raise ConfigError(f"{where}.name", name, "must be a non-empty string")
    if "elastic_modulus_Pa" not in raw:
        raise ConfigError(f"{where}.elastic_modulus_Pa", "<missing>", "is required (Pa)")
    modulus = limits.ELASTIC_MODULUS_PA.check(f"{where}.elastic_modulus_Pa",
                                              raw["elastic_modulus_Pa"])
    aliases = raw.get("aliases", [])
    if not isinstance(aliases, list) or not all(isinstance(a, str) for a in aliases):
        raise ConfigError(f"{where}.aliases", aliases, "must be a list of names")
    source = raw.get("source", "")
    if not isinstance(source, str):
        raise ConfigError(f"{where}.source", source, "must be text")
    return Material(name.strip(), modulus, " ".join(source.split()),
                    tuple(a.strip() for a in aliases), table)


def read_materials(path: str | Path) -> MaterialTable:
    """Read a materials table (the layout of ``data/materials.yaml``); InputError naming the
    file and the field on any broken rule."""
    text = read_vehicle_text(path)
    data = parse_yaml_text(text, str(path))
    shown = printable(str(path), 200)
    try:
        if not isinstance(data, Mapping) or set(data) != {"materials"}:
            raise ConfigError("<file>", "<not a table>", "must be a mapping with one key, "
                              "materials: a list of {name, elastic_modulus_Pa, source}")
        raw = data["materials"]
        if not isinstance(raw, list):
            raise ConfigError("materials", raw, "must be a list")
        limits.check_count("materials", raw, limits.MAX_MATERIALS, "materials")
        return MaterialTable(tuple(_entry(item, i, shown) for i, item in enumerate(raw)))
    except ConfigError as err:
        raise InputError(f"{shown}: {err}") from None


def load_materials(extra: str | Path | None = None) -> MaterialTable:
    """The default table, with the entries of the table file ``extra`` (if given) replacing or
    adding to it."""
    table = read_materials(DEFAULT_TABLE)
    return table if extra is None else table.merged(read_materials(extra))
