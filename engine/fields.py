"""Value types of scene-file fields, and the marks a component dataclass's fields carry.

A field type knows what it expects (said in words, for error messages), turns a TOML
value into its canonical form (plain floats, lists, dicts: what a TOML writer takes), and
turns a component's value (numpy arrays, tuples) back into that form for saving. Checking
and saving share these types, so a saved scene always loads.

Component dataclasses (the engine's and plugins') say everything the scene format needs
in their type hints: ``Annotated[float, Range(1, 179), Doc("vertical, degrees")]``,
``Literal["reflect", "portal"]``, or a field type itself (``Annotated[dict[str, str],
AssetMap("texture")]``); :mod:`engine.scene.schema` derives the tables from them. This
module imports nothing of the engine, so ``engine.components`` can use it.
"""

from __future__ import annotations

import difflib
import math
import re
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import PurePosixPath
from typing import Any, TypeAlias

import numpy as np

UNIFORM_NAME = re.compile(r"^u_[A-Za-z0-9_]{1,62}$")
IDENTIFIER = re.compile(r"^[A-Za-z_][A-Za-z0-9_-]{0,63}$")
MAX_TEXT = 256

# (kind, path, subpath) of one asset a value names: the subpath holds table keys and list
# indices below the field, as in Invalid.subpath.
AssetUse: TypeAlias = tuple[str, str, tuple[str | int, ...]]


class Invalid(Exception):
    """One value is wrong; the loader adds the file, entity and field path around it."""

    def __init__(
        self,
        expected: str,
        found: Any = None,
        *,
        subpath: Sequence[str | int] = (),
        suggestion: str | None = None,
        found_text: str | None = None,
    ) -> None:
        super().__init__(expected)
        self.expected = expected
        self.found = found_text if found_text is not None else describe(found)
        self.subpath = tuple(subpath)
        self.suggestion = suggestion


def describe(value: Any) -> str:
    """A short description of a TOML value, for the "found ..." half of a message."""
    if isinstance(value, bool):
        return f"{str(value).lower()} (a boolean)"
    if isinstance(value, int):
        return f"{value} (an integer)"
    if isinstance(value, float):
        return f"{value!r} (a number)"
    if isinstance(value, str):
        text = value if len(value) <= 40 else value[:37] + "..."
        return f"{text!r} (text)"
    if isinstance(value, Mapping):
        keys = ", ".join(list(map(str, value))[:4])
        return f"a table with keys {{{keys}}}" if value else "an empty table"
    if isinstance(value, (list, tuple)):
        return f"an array of {len(value)}"
    return type(value).__name__


def suggest(name: str, known: Iterable[str]) -> str | None:
    """The nearest known name, if one is close enough to be a typo."""
    close = difflib.get_close_matches(name, list(known), n=1, cutoff=0.6)
    return close[0] if close else None


def short_float(value: float) -> float:
    """The shortest decimal that reads back as the same float32 (0.9, not 0.8999999761...)."""
    return float(str(np.float32(value)))


class FieldType:
    """Base: ``expected`` in words, ``parse`` a TOML value, ``dump`` a component value,
    ``build`` the value a component gets from a canonical one (a fresh copy: canonical
    values may be shared between entities made from one prefab)."""

    @property
    def expected(self) -> str:
        """What a valid value is, in words (subclasses override it with text or a property)."""
        return "a value"

    def parse(self, value: Any) -> Any:
        raise NotImplementedError

    def dump(self, value: Any) -> Any:
        return value

    def build(self, value: Any) -> Any:
        return copy_plain(value)

    def assets(self, value: Any) -> list[AssetUse]:
        """``(kind, path, subpath)`` for every asset this value names; none by default."""
        return []


# Components store float32: anything larger would turn into infinity there.
MAX_MAGNITUDE = 1e30


def _number(value: Any) -> float | int:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise Invalid("a number", value)
    if isinstance(value, float) and not math.isfinite(value):
        raise Invalid("a finite number", value)
    if abs(value) > MAX_MAGNITUDE:
        raise Invalid("a number no larger than 1e30", value)
    return value


@dataclass(frozen=True)
class Number(FieldType):
    """A finite number, optionally bounded; ``integer`` asks for a whole number."""

    minimum: float | None = None
    maximum: float | None = None
    above: float | None = None  # exclusive lower bound
    integer: bool = False

    @property
    def expected(self) -> str:
        noun = "a whole number" if self.integer else "a number"
        if self.minimum is not None and self.maximum is not None:
            return f"{noun} from {_fmt(self.minimum)} to {_fmt(self.maximum)}"
        if self.above is not None:
            return f"{noun} greater than {_fmt(self.above)}"
        if self.minimum is not None:
            return f"{noun} of at least {_fmt(self.minimum)}"
        if self.maximum is not None:
            return f"{noun} of at most {_fmt(self.maximum)}"
        return noun

    def parse(self, value: Any) -> float | int:
        try:
            number = _number(value)
        except Invalid:
            raise Invalid(self.expected, value) from None
        if self.integer and not isinstance(number, int):
            if not float(number).is_integer():
                raise Invalid(self.expected, value)
            number = int(number)
        if (
            (self.minimum is not None and number < self.minimum)
            or (self.maximum is not None and number > self.maximum)
            or (self.above is not None and number <= self.above)
        ):
            raise Invalid(self.expected, value)
        return int(number) if self.integer else float(number)

    def dump(self, value: Any) -> float | int:
        return int(value) if self.integer else float(value)


def copy_plain(value: Any) -> Any:
    """A copy of nested dicts and lists (canonical values hold nothing else mutable)."""
    if isinstance(value, dict):
        return {k: copy_plain(v) for k, v in value.items()}
    if isinstance(value, list):
        return [copy_plain(v) for v in value]
    return value


def _fmt(number: float) -> str:
    return str(int(number)) if float(number).is_integer() else str(number)


@dataclass(frozen=True)
class Boolean(FieldType):
    expected = "true or false"

    def parse(self, value: Any) -> bool:
        if not isinstance(value, bool):
            raise Invalid(self.expected, value)
        return value

    def dump(self, value: Any) -> bool:
        return bool(value)


@dataclass(frozen=True)
class Text(FieldType):
    """A string; ``choices`` limits it to a set (with a suggestion), ``pattern`` to a form."""

    choices: tuple[str, ...] = ()
    pattern: re.Pattern[str] | None = None
    pattern_words: str = ""

    @property
    def expected(self) -> str:
        if self.choices:
            return "one of " + ", ".join(repr(c) for c in self.choices)
        return self.pattern_words or "text"

    def parse(self, value: Any) -> str:
        if not isinstance(value, str):
            raise Invalid(self.expected, value)
        if self.choices and value not in self.choices:
            raise Invalid(self.expected, value, suggestion=suggest(value, self.choices))
        if self.pattern is not None and not self.pattern.match(value):
            raise Invalid(self.expected, value)
        if len(value) > MAX_TEXT:
            raise Invalid(f"text of at most {MAX_TEXT} characters", value)
        return value

    def dump(self, value: Any) -> str:
        return str(value)


@dataclass(frozen=True)
class Program(Text):
    """A shader program's name; the loader checks NAME.vert and NAME.frag exist."""

    pattern: re.Pattern[str] | None = IDENTIFIER
    pattern_words: str = "a shader program name (letters, digits, _, -)"


@dataclass(frozen=True)
class Vector(FieldType):
    """``size`` finite numbers; optional bounds; ``nonzero`` rejects 0 (a flat scale)."""

    size: int = 3
    minimum: float | None = None
    maximum: float | None = None
    nonzero: bool = False

    @property
    def expected(self) -> str:
        text = f"an array of {self.size} numbers"
        if self.minimum is not None and self.maximum is not None:
            text += f", each from {_fmt(self.minimum)} to {_fmt(self.maximum)}"
        if self.nonzero:
            text += ", none of them 0 (or within 1e-6 of it)"
        return text

    def parse(self, value: Any) -> list[float]:
        if not isinstance(value, list) or len(value) != self.size:
            raise Invalid(self.expected, value)
        out: list[float] = []
        for i, item in enumerate(value):
            try:
                number = float(_number(item))
            except Invalid:
                raise Invalid(self.expected, item, subpath=(i,)) from None
            if (
                (self.minimum is not None and number < self.minimum)
                or (self.maximum is not None and number > self.maximum)
                or (self.nonzero and abs(number) < 1e-6)  # a flat scale has no normals
            ):
                raise Invalid(self.expected, item, subpath=(i,))
            out.append(number)
        return out

    def dump(self, value: Any) -> list[float]:
        array = np.asarray(value)
        if array.dtype == np.float32:
            return [short_float(v) for v in array.reshape(-1)]
        return [float(v) for v in array.reshape(-1)]


@dataclass(frozen=True)
class Matrix4(FieldType):
    """A 4x4 matrix written as four rows of four numbers (rows as you read them)."""

    expected = "four rows of four numbers"

    def parse(self, value: Any) -> list[list[float]]:
        row = Vector(4)
        if not isinstance(value, list) or len(value) != 4:
            raise Invalid(self.expected, value)
        rows: list[list[float]] = []
        for i, item in enumerate(value):
            try:
                rows.append(row.parse(item))
            except Invalid as exc:
                raise Invalid(
                    self.expected, None, subpath=(i, *exc.subpath), found_text=exc.found
                ) from None
        return rows

    def dump(self, value: Any) -> list[list[float]]:
        array = np.asarray(value, dtype=np.float32).reshape(4, 4)
        return [[short_float(v) for v in row] for row in array]


def check_asset_path(value: Any, what: str) -> str:
    """Reject absolute paths and ``..`` before anything touches the disk."""
    if not isinstance(value, str) or not value:
        raise Invalid(f"a relative path to {what}", value)
    if "\x00" in value or len(value) > MAX_TEXT:
        raise Invalid(f"a relative path to {what}", value)
    text = value.replace("\\", "/")
    path = PurePosixPath(text)
    if path.is_absolute() or (len(text) > 1 and text[1] == ":"):
        raise Invalid(f"a path relative to the scene or the asset roots (to {what})", value)
    if ".." in path.parts:
        raise Invalid(f"a path inside the asset roots (no '..') to {what}", value)
    return value


PROBE_PREFIX = "probe:"  # engine.render.reflections.PROBE_PREFIX
ASSET_WORDS = {
    "texture": "an image file",
    "cubemap": "a cube-map folder (six faces, or a cubemap.toml naming them)",
    "heightmap": "a heightmap file (.raw or grayscale .png)",
    "model": "a model file (.gltf, .glb or .obj)",
    "sound": "a sound file (.wav or .ogg)",
    "font": "a font file (.ttf or .otf)",
}


@dataclass(frozen=True)
class Asset(FieldType):
    """A path to an asset; whether it exists is checked by the loader with the finder."""

    kind: str = "texture"

    @property
    def expected(self) -> str:
        return f"a relative path to {ASSET_WORDS[self.kind]}"

    def parse(self, value: Any) -> str:
        return check_asset_path(value, ASSET_WORDS[self.kind])

    def assets(self, value: Any) -> list[AssetUse]:
        return [(self.kind, value, ())] if value else []


@dataclass(frozen=True)
class OptionalAsset(Asset):
    """An asset path that may be left out (``""`` in a saved file means none)."""

    def parse(self, value: Any) -> str:
        if value == "":
            return ""
        return super().parse(value)

    def dump(self, value: Any) -> str:
        return value or ""


@dataclass(frozen=True)
class AssetMap(FieldType):
    """A table from sampler uniform (``u_...``) to an asset path."""

    kind: str = "texture"

    @property
    def expected(self) -> str:
        return f"a table of sampler (u_...) = path to {ASSET_WORDS[self.kind]}"

    def parse(self, value: Any) -> dict[str, str]:
        if not isinstance(value, dict):
            raise Invalid(self.expected, value)
        out: dict[str, str] = {}
        for key, path in value.items():
            if not UNIFORM_NAME.match(key):
                raise Invalid("a sampler name like u_diffuse", key, subpath=(key,))
            try:
                out[key] = check_asset_path(path, ASSET_WORDS[self.kind])
            except Invalid as exc:
                raise Invalid(exc.expected, path, subpath=(key,)) from None
        return out

    def dump(self, value: Any) -> dict[str, str]:
        return {str(k): str(v) for k, v in value.items()}

    def assets(self, value: Any) -> list[AssetUse]:
        # probe:<entity> is a cube map a reflection probe draws, not a folder on disk: the
        # loader checks that the entity exists and carries a reflection_probe.
        return [
            (self.kind, path, (key,))
            for key, path in value.items()
            if not (self.kind == "cubemap" and path.startswith(PROBE_PREFIX))
        ]


UNIFORM_SIZES = (1, 2, 3, 4, 9, 16)


def _uniform_value(value: Any) -> Any:
    if isinstance(value, bool):
        return value
    if isinstance(value, (int, float)):
        return _number(value)
    if isinstance(value, list) and len(value) in UNIFORM_SIZES:
        return [float(_number(v)) for v in value]
    raise Invalid("a number, true/false, or an array of 1-4, 9 or 16 numbers", value)


@dataclass(frozen=True)
class Uniforms(FieldType):
    """Shader uniforms: ``u_name = number | bool | [numbers]``."""

    expected = "a table of uniforms (u_name = number, true/false or array of numbers)"

    def parse(self, value: Any) -> dict[str, Any]:
        if not isinstance(value, dict):
            raise Invalid(self.expected, value)
        out: dict[str, Any] = {}
        for key, item in value.items():
            if not UNIFORM_NAME.match(key):
                raise Invalid("a uniform name like u_shininess", key, subpath=(key,))
            try:
                out[key] = _uniform_value(item)
            except Invalid as exc:
                raise Invalid(exc.expected, item, subpath=(key,)) from None
        return out

    def build(self, value: Any) -> dict[str, Any]:
        # Shaders take sequences; tuples, so nobody mistakes one for a list to edit.
        return {k: tuple(v) if isinstance(v, list) else v for k, v in value.items()}

    def dump(self, value: Any) -> dict[str, Any]:
        out: dict[str, Any] = {}
        for key, item in value.items():
            if isinstance(item, (bool, np.bool_)):
                out[key] = bool(item)
            elif isinstance(item, (int, np.integer)):
                out[key] = int(item)
            elif isinstance(item, (float, np.floating)):
                out[key] = float(item)
            else:
                out[key] = Vector(np.asarray(item).size).dump(item)
        return out


@dataclass(frozen=True)
class SamplerMap(FieldType):
    """Sampler uniform -> wrap and filter words (``u_diffuse = "clamp mirror"``)."""

    expected = (
        "a table of sampler (u_...) = 'wrap_s wrap_t min mag' (repeat, clamp or mirror; "
        "nearest, linear or *_mipmap_*)"
    )

    def parse(self, value: Any) -> dict[str, str]:
        from engine.errors import TarnError
        from engine.render.samplers import parse_sampler

        if not isinstance(value, dict):
            raise Invalid(self.expected, value)
        out: dict[str, str] = {}
        for key, spec in value.items():
            if not UNIFORM_NAME.match(key):
                raise Invalid("a sampler name like u_diffuse", key, subpath=(key,))
            if not isinstance(spec, str):
                raise Invalid(self.expected, spec, subpath=(key,))
            try:
                parse_sampler(spec)
            except TarnError as exc:
                raise Invalid(str(exc), spec, subpath=(key,)) from None
            out[key] = spec
        return out

    def dump(self, value: Any) -> dict[str, str]:
        return {str(k): str(v) for k, v in value.items()}


@dataclass(frozen=True)
class Settings(FieldType):
    """Free settings for a pass: names to numbers, booleans, text or arrays of numbers."""

    expected = "a table of settings (name = number, true/false, text or array of numbers)"

    def parse(self, value: Any) -> dict[str, Any]:
        if not isinstance(value, dict):
            raise Invalid(self.expected, value)
        out: dict[str, Any] = {}
        for key, item in value.items():
            if not IDENTIFIER.match(key):
                raise Invalid("a setting name (letters, digits, _ and -)", key, subpath=(key,))
            if isinstance(item, str):
                out[key] = Text().parse(item)
                continue
            try:
                if isinstance(item, list):
                    if not 1 <= len(item) <= 16:
                        raise Invalid("an array of 1 to 16 numbers", item)
                    out[key] = [float(_number(v)) for v in item]
                else:
                    out[key] = _uniform_value(item)
            except Invalid:
                raise Invalid(self.expected, item, subpath=(key,)) from None
        return out

    def dump(self, value: Any) -> dict[str, Any]:
        out: dict[str, Any] = {}
        for key, item in value.items():
            if isinstance(item, str):
                out[key] = item
            else:
                out[key] = Uniforms().dump({key: item})[key]
        return out


@dataclass(frozen=True)
class Params(FieldType):
    """Mesh builder parameters: names to numbers; which names depends on the mesh kind."""

    expected = "a table of numbers"

    def parse(self, value: Any) -> dict[str, float]:
        if not isinstance(value, dict):
            raise Invalid(self.expected, value)
        out: dict[str, float] = {}
        for key, item in value.items():
            try:
                out[key] = float(_number(item))
            except Invalid:
                raise Invalid("a number", item, subpath=(key,)) from None
        return out

    def dump(self, value: Any) -> dict[str, float]:
        return {str(k): float(v) for k, v in value.items()}


MAX_ITEMS = 1024


@dataclass(frozen=True)
class ListOf(FieldType):
    """An array of up to ``limit`` values of one field type (numbers, text, ...)."""

    item: FieldType = Number()
    limit: int = MAX_ITEMS

    @property
    def expected(self) -> str:
        return f"an array of at most {self.limit} values, each {self.item.expected}"

    def parse(self, value: Any) -> list[Any]:
        if not isinstance(value, list) or len(value) > self.limit:
            raise Invalid(self.expected, value)
        out: list[Any] = []
        for i, item in enumerate(value):
            try:
                out.append(self.item.parse(item))
            except Invalid as exc:
                raise Invalid(
                    exc.expected, None, subpath=(i, *exc.subpath), found_text=exc.found
                ) from None
        return out

    def dump(self, value: Any) -> list[Any]:
        return [self.item.dump(v) for v in value]

    def build(self, value: Any) -> list[Any]:
        return [self.item.build(v) for v in value]

    def assets(self, value: Any) -> list[AssetUse]:
        found: list[AssetUse] = []
        for i, item in enumerate(value):
            found += [(kind, path, (i, *sub)) for kind, path, sub in self.item.assets(item)]
        return found


# ---- marks a component field's type hint may carry (typing.Annotated metadata) ----------


@dataclass(frozen=True)
class Doc:
    """What the field means, for the docs and the error messages' readers."""

    text: str


@dataclass(frozen=True)
class Range:
    """Bounds of a number, or of each number of a vector: ``minimum``..``maximum``
    inclusive, ``above`` exclusive (``Range(above=0)``: greater than 0)."""

    minimum: float | None = None
    maximum: float | None = None
    above: float | None = None


@dataclass(frozen=True)
class NonZero:
    """No number of the vector may be 0 (a scale of 0 flattens the mesh)."""


@dataclass(frozen=True)
class Key:
    """The field's name in a scene file, where it differs from the attribute (``pass``)."""

    name: str


@dataclass(frozen=True)
class Runtime:
    """Not part of the scene format: run-time state a system keeps on the component."""
