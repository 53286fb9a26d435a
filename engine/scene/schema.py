"""What a scene file may say about each component, derived from the component dataclasses.

A component's dataclass is the one place its fields, types, defaults, ranges and docs are
written (``engine/components.py``, or a plugin's module): :func:`component_spec` reads its
type hints (``typing.Annotated`` marks from :mod:`engine.fields`, ``Literal`` for a choice,
a nested dataclass for a nested table) and builds the :class:`ComponentSpec` that both the
loader checks with and the saver writes with, so the two never disagree. Components are
keyed by the TOML table name an author writes (``transform``, ``material``, a plugin's
entry-point name); :data:`COMPONENTS` holds the built-in vocabulary, a :class:`Schema` the
vocabulary of one scene (built-ins plus the installed plugins' components).
"""

from __future__ import annotations

import dataclasses
import types
import typing
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Annotated, Any, Literal, Union, get_args, get_origin

import numpy as np

from engine.components import (
    Animation,
    Antialiasing,
    Camera,
    Character,
    Collider,
    Follow,
    Light,
    Material,
    Mesh,
    Model,
    Parent,
    PassSettings,
    ReflectionProbe,
    Reflective,
    RigidBody,
    ScreenImage,
    ScreenText,
    Skybox,
    Sound,
    Sun,
    Sway,
    Terrain,
    Transform,
    Water,
)
from engine.errors import PluginError
from engine.fields import (
    AssetUse,
    Boolean,
    Doc,
    FieldType,
    Invalid,
    Key,
    ListOf,
    NonZero,
    Number,
    OptionalAsset,
    Params,
    Range,
    Runtime,
    Text,
    Vector,
    describe,
    suggest,
)

REQUIRED: Any = object()  # a field with no default: the author must give it

# Parameters each mesh builder understands (engine.resources.manager.build_mesh_data).
MESH_PARAMS: Mapping[str, Mapping[str, Number]] = MappingProxyType(
    {
        "quad": {},
        "cube": {},
        "sphere": {
            "segments": Number(3, 1024, integer=True),
            "rings": Number(2, 512, integer=True),
        },
        "heightmap": {
            "cell_size": Number(above=0.0),
            "height_scale": Number(-1e6, 1e6),
            "uv_scale": Number(above=0.0),
        },
    }
)


@dataclass(frozen=True)
class Field:
    """One field of a component table: its TOML key, the dataclass attribute, its type.

    ``convert`` turns the field type's built value into what the attribute holds (a tuple,
    a float32 array, a nested component), as the dataclass's type hint says.
    """

    key: str
    type: FieldType
    default: Any = REQUIRED
    attribute: str = ""
    doc: str = ""
    convert: Callable[[Any], Any] | None = field(default=None, compare=False)

    @property
    def attr(self) -> str:
        return self.attribute or self.key

    def make(self, value: Any) -> Any:
        built = self.type.build(value)
        return built if self.convert is None else self.convert(built)


Check = Callable[[dict[str, Any]], None]


@dataclass(frozen=True)
class ComponentSpec:
    """A component's table in a scene file and how to build and dump the dataclass.

    ``requires`` names the other tables an entity needs for this one to be drawn (a pass
    marker's transform, mesh and material); ``samplers`` the material cube maps its pass
    reads; ``check`` is a cross-field rule raising :class:`~engine.fields.Invalid`.
    """

    key: str
    cls: type
    fields: tuple[Field, ...]
    doc: str = ""
    requires: tuple[str, ...] = ()
    samplers: tuple[str, ...] = ()
    check: Check | None = None
    built_check: bool = False  # build once while loading: the class's __post_init__ checks
    # A field whose value may stand for the whole table: parent = "boat" is
    # parent = { name = "boat" }; saving writes the short form.
    shorthand: str | None = None
    by_key: dict[str, Field] = field(default_factory=dict, compare=False, repr=False)

    def __post_init__(self) -> None:
        self.by_key.update({f.key: f for f in self.fields})

    def defaults(self) -> dict[str, Any]:
        return {f.key: _copy(f.default) for f in self.fields if f.default is not REQUIRED}

    def required(self) -> list[str]:
        return [f.key for f in self.fields if f.default is REQUIRED]

    def make(self, values: Mapping[str, Any]) -> Any:
        """Build the component from complete canonical values (copies; never shares)."""
        return self.cls(**{f.attr: f.make(values[f.key]) for f in self.fields})

    def dump(self, component: Any) -> dict[str, Any]:
        """The component's canonical values: what a scene file would say to rebuild it."""
        return {f.key: f.type.dump(getattr(component, f.attr)) for f in self.fields}


def _copy(value: Any) -> Any:
    if isinstance(value, dict):
        return {k: _copy(v) for k, v in value.items()}
    if isinstance(value, list):
        return [_copy(v) for v in value]
    return value


# ---- deriving a spec from a dataclass ---------------------------------------------------


@dataclass(frozen=True)
class Table(FieldType):
    """A nested table: another dataclass's fields, checked like a component's."""

    spec: ComponentSpec | None = None

    @property
    def expected(self) -> str:
        assert self.spec is not None
        names = ", ".join(self.spec.by_key) or "no fields"
        return f"a table of {self.spec.key} fields ({names})"

    def parse(self, value: Any) -> dict[str, Any]:
        spec = self.spec
        assert spec is not None
        if not isinstance(value, dict):
            raise Invalid(self.expected, value)
        values = spec.defaults()
        for key, raw in value.items():
            item = spec.by_key.get(key)
            if item is None:
                names = ", ".join(spec.by_key) or "no fields"
                raise Invalid(
                    f"a field of {spec.key} ({names})",
                    key,
                    subpath=(key,),
                    suggestion=suggest(key, spec.by_key),
                )
            try:
                values[key] = item.type.parse(raw)
            except Invalid as exc:
                raise Invalid(
                    exc.expected,
                    None,
                    subpath=(key, *exc.subpath),
                    suggestion=exc.suggestion,
                    found_text=exc.found,
                ) from None
        for key in spec.required():
            if key not in values:
                raise Invalid(
                    f"a {key} ({spec.by_key[key].type.expected})",
                    None,
                    subpath=(key,),
                    found_text="nothing",
                )
        return values

    def dump(self, value: Any) -> dict[str, Any]:
        assert self.spec is not None
        return self.spec.dump(value)

    def build(self, value: Any) -> Any:
        assert self.spec is not None
        return self.spec.make(value)

    def assets(self, value: Any) -> list[AssetUse]:
        assert self.spec is not None
        found: list[AssetUse] = []
        for item in self.spec.fields:
            for kind, path, sub in item.type.assets(value[item.key]):
                found.append((kind, path, (item.key, *sub)))
        return found


def component_spec(
    key: str,
    cls: type,
    *,
    check: Check | None = None,
    doc: str | None = None,
    built_check: bool = False,
) -> ComponentSpec:
    """The scene table ``key`` for the dataclass ``cls``, read from its type hints.

    Raises :class:`~engine.errors.PluginError` naming the class and field when a field
    cannot be written in a scene file (a type with no TOML form, a default outside its
    own range), so a plugin's mistake shows when it is installed, not in some scene.
    """
    where = f"{cls.__module__}.{cls.__qualname__}"
    if not (isinstance(cls, type) and dataclasses.is_dataclass(cls)):
        raise PluginError(f"component {key!r}: {where} is not a dataclass")
    try:
        hints = typing.get_type_hints(cls, include_extras=True)
    except Exception as exc:  # a hint naming something its module does not define
        raise PluginError(f"component {key!r}: the type hints of {where} fail: {exc}") from exc
    fields: list[Field] = []
    for item in dataclasses.fields(cls):
        if not item.init:
            continue
        base, marks = _unwrap(hints[item.name])
        has_default = (
            item.default is not dataclasses.MISSING
            or item.default_factory is not dataclasses.MISSING
        )
        if item.name.startswith("_") or any(isinstance(m, Runtime) for m in marks):
            if not has_default:
                raise PluginError(f"{where}.{item.name}: run-time state needs a default")
            continue
        kind, convert = _field_type(base, marks, f"{where}.{item.name}")
        default = REQUIRED
        if has_default:
            value = item.default
            if value is dataclasses.MISSING:
                factory = item.default_factory
                assert callable(factory)  # has_default: no default, so a factory
                value = factory()
            default = _default(kind, value, f"{where}.{item.name}")
        name = next((m.name for m in marks if isinstance(m, Key)), item.name)
        text = next((m.text for m in marks if isinstance(m, Doc)), item.metadata.get("doc", ""))
        fields.append(
            Field(
                name,
                kind,
                default,
                attribute=item.name if name != item.name else "",
                doc=text,
                convert=convert,
            )
        )
    requires: tuple[str, ...] = tuple(getattr(cls, "scene_requires", ()))
    samplers: tuple[str, ...] = tuple(getattr(cls, "cube_samplers", ()))
    if doc is None:
        doc = (cls.__doc__ or "").strip().split("\n\n")[0].replace("\n", " ")
    shorthand = getattr(cls, "scene_shorthand", None)
    return ComponentSpec(
        key, cls, tuple(fields), doc, requires, samplers, check, built_check, shorthand
    )


def _unwrap(hint: Any) -> tuple[Any, tuple[Any, ...]]:
    """``Annotated[T, a, b]`` -> ``(T, (a, b))`` (nested Annotated flatten by themselves)."""
    if get_origin(hint) is Annotated:
        base, *marks = get_args(hint)
        return base, tuple(marks)
    return hint, ()


def _bounds(marks: tuple[Any, ...]) -> dict[str, float | None]:
    found = [m for m in marks if isinstance(m, Range)]
    if not found:
        return {}
    bound = found[-1]
    return {"minimum": bound.minimum, "maximum": bound.maximum, "above": bound.above}


def _field_type(
    base: Any, marks: tuple[Any, ...], where: str
) -> tuple[FieldType, Callable[[Any], Any] | None]:
    """The field type and attribute conversion a type hint (and its marks) ask for."""
    given = [m for m in marks if isinstance(m, FieldType)]
    convert = _converter(base)
    if given:
        return given[-1], convert
    bounds = _bounds(marks)
    origin = get_origin(base)
    if base is bool:
        return Boolean(), None
    if base is int or base is float:
        return Number(**bounds, integer=base is int), None
    if base is str:
        return Text(), None
    if origin is Literal:
        choices = get_args(base)
        if not choices or not all(isinstance(c, str) for c in choices):
            raise PluginError(f"{where}: a Literal field must list text choices")
        return Text(choices=tuple(choices)), None
    if origin is tuple:
        items = get_args(base)
        if items and all(i is float for i in items):
            low, high = bounds.get("minimum"), bounds.get("maximum")
            nonzero = any(isinstance(m, NonZero) for m in marks)
            return Vector(len(items), low, high, nonzero), tuple
        if len(items) == 2 and items[1] is Ellipsis:
            item, _ = _field_type(items[0], marks, where)
            return ListOf(item), tuple
    if origin is list:
        (item_hint,) = get_args(base) or (None,)
        if item_hint is not None:
            item, item_convert = _field_type(*_unwrap(item_hint), where)
            if item_convert is None:
                return ListOf(item), None
    if origin is dict and get_args(base) in ((str, float), (str, int)):
        return Params(), None
    if isinstance(base, type) and dataclasses.is_dataclass(base):
        nested = component_spec(base.__name__.lower(), base)
        return Table(nested), None
    if origin in (Union, types.UnionType) and type(None) in get_args(base):
        raise PluginError(
            f"{where}: an optional field needs a field type that says how a scene leaves "
            "it out (such as OptionalAsset); a TOML file cannot write None"
        )
    if base is np.ndarray:
        raise PluginError(f"{where}: say the array's shape: Annotated[np.ndarray, Vector(3)]")
    raise PluginError(
        f"{where}: a scene file cannot hold a {_hint_text(base)}; use bool, int, float, "
        "str, a Literal of texts, a tuple of floats, a list, a nested dataclass, or "
        "Annotated[..., <an engine.fields field type>]"
    )


def _converter(base: Any) -> Callable[[Any], Any] | None:
    """What the attribute holds: a numpy array, a tuple, None for an empty optional."""
    if base is np.ndarray:
        return _float32
    origin = get_origin(base)
    if origin is tuple:
        return tuple
    if origin in (Union, types.UnionType) and type(None) in get_args(base):
        return _none_if_empty
    return None


def _float32(value: Any) -> np.ndarray:
    return np.array(value, dtype=np.float32)


def _none_if_empty(value: Any) -> Any:
    return value if value not in ("", None) else None


def _default(kind: FieldType, value: Any, where: str) -> Any:
    """The canonical form of a dataclass default, which must be a value a scene may give."""
    try:
        canonical = kind.dump(value)
        if not (isinstance(kind, OptionalAsset) and canonical == ""):
            kind.parse(canonical)
    except Invalid as exc:
        raise PluginError(
            f"{where}: the default {describe(value)} is not a value the field takes "
            f"({exc.expected})"
        ) from None
    except Exception as exc:
        raise PluginError(f"{where}: the default {value!r} has no scene form ({exc})") from None
    return canonical


def _hint_text(hint: Any) -> str:
    return getattr(hint, "__name__", None) or str(hint)


# ---- cross-field rules of the built-in components ----------------------------------------


def _check_mesh(values: dict[str, Any]) -> None:
    kind = values["kind"]
    allowed = MESH_PARAMS[kind]
    params: dict[str, float] = {}
    for name, number in values["params"].items():
        if name not in allowed:
            names = ", ".join(allowed) or "none"
            raise Invalid(
                f"a parameter of a {kind} mesh ({names})",
                name,
                subpath=("params", name),
                suggestion=suggest(name, allowed),
            )
        try:
            params[name] = float(allowed[name].parse(number))
        except Invalid as exc:
            raise Invalid(exc.expected, number, subpath=("params", name)) from None
    values["params"] = params  # a new dict: the old one may be a prefab's, shared
    if kind == "heightmap" and not values["source"]:
        raise Invalid("a heightmap file for a heightmap mesh", "", subpath=("source",))


def _check_camera(values: dict[str, Any]) -> None:
    if values["far"] <= values["near"]:
        raise Invalid(
            f"a far plane beyond the near plane ({values['near']})",
            values["far"],
            subpath=("far",),
        )


def _check_sun(values: dict[str, Any]) -> None:
    direction = np.asarray(values["direction"], dtype=np.float64)
    if not np.all(np.isfinite(direction)) or float(np.linalg.norm(direction)) < 1e-6:
        raise Invalid("a direction that is not zero", values["direction"], subpath=("direction",))


def _check_character(values: dict[str, Any]) -> None:
    if values["height"] < 2.0 * values["radius"]:
        raise Invalid(
            f"a height of at least twice the radius ({2.0 * values['radius']})",
            values["height"],
            subpath=("height",),
        )


COMPONENT_SPECS: tuple[ComponentSpec, ...] = (
    component_spec(
        "transform",
        Transform,
        doc="where the entity is: position, Euler rotation in degrees, scale",
    ),
    component_spec(
        "mesh",
        Mesh,
        check=_check_mesh,
        doc="which geometry: a quad, cube, sphere or a heightmap file",
    ),
    component_spec(
        "material",
        Material,
        doc="how to shade it: shader program, textures, cube maps, uniforms, blending",
    ),
    component_spec(
        "camera",
        Camera,
        check=_check_camera,
        doc="a perspective camera; the first active one draws the frame",
    ),
    component_spec(
        "follow",
        Follow,
        doc='a camera rig trailing an entity: follow = { target = "player" }',
    ),
    component_spec("light", Light, doc="a point light"),
    component_spec(
        "sun",
        Sun,
        check=_check_sun,
        doc="a directional light with cascaded shadow maps (one per scene)",
    ),
    component_spec("skybox", Skybox, doc="the background sky, a cube-map folder"),
    component_spec("terrain", Terrain, doc="drawn by the lit terrain pass"),
    component_spec(
        "water", Water, doc="drawn by the water pass: translucent, reflecting its cube map, flowing"
    ),
    component_spec(
        "reflective",
        Reflective,
        doc="drawn by the reflective pass: a mirror or portal onto the material's u_cube",
    ),
    component_spec(
        "reflection_probe",
        ReflectionProbe,
        check=_check_camera,
        doc="draws the scene around its position into the cube map probe:<entity name>",
    ),
    component_spec(
        "antialiasing",
        Antialiasing,
        doc="multisample anti-aliasing of the frame (--msaa N overrides it)",
    ),
    component_spec(
        "model",
        Model,
        doc="a model file's node tree, drawn by the lit pass under this entity's transform",
    ),
    component_spec(
        "parent",
        Parent,
        doc="compose this entity's transform under another's: parent = \"boat\"",
    ),
    component_spec(
        "sway",
        Sway,
        doc="rock the entity's model (and its children) as on water, from scene time",
    ),
    component_spec(
        "animation",
        Animation,
        doc="play one of the model's animation clips, from scene time",
    ),
    component_spec(
        "sound",
        Sound,
        doc="a sound the entity makes: an effect or music, positional or everywhere",
    ),
    component_spec(
        "text",
        ScreenText,
        doc="a string over the picture (a score): anchored, sized in points, drawn by hud",
    ),
    component_spec(
        "image",
        ScreenImage,
        doc="an image over the picture (an icon): anchored, sized in points, drawn by hud",
    ),
    component_spec(
        "collider",
        Collider,
        doc="a shape that touches others: contacts, or a trigger's enter and exit events",
    ),
    component_spec(
        "character",
        Character,
        check=_check_character,
        doc="a capsule walked by the game: slides, climbs steps, falls and jumps",
    ),
    component_spec(
        "rigid_body",
        RigidBody,
        doc="a body pybullet moves (the physics extra): falls, bounces, rests",
    ),
    component_spec(
        "pass_settings",
        PassSettings,
        doc="settings for one render pass, by name (a plugin's knobs)",
    ),
)

# Read-only views: the schema is shared by every loader and saver in the process.
COMPONENTS: Mapping[str, ComponentSpec] = MappingProxyType(
    {spec.key: spec for spec in COMPONENT_SPECS}
)
BY_TYPE: Mapping[type, ComponentSpec] = MappingProxyType(
    {spec.cls: spec for spec in COMPONENT_SPECS}
)
ENTITY_KEYS = ("name", "prefab")


@dataclass(frozen=True)
class Schema:
    """One scene's component vocabulary: the built-ins plus the plugins' components.

    ``unusable`` maps a table name a plugin registered to why it cannot be used (its
    plugin failed to load): a scene naming it gets that reason, other scenes load.
    """

    components: Mapping[str, ComponentSpec] = field(default_factory=lambda: COMPONENTS)
    unusable: Mapping[str, str] = field(default_factory=dict)
    by_type: Mapping[type, ComponentSpec] = field(default_factory=dict, compare=False)

    def __post_init__(self) -> None:
        if not self.by_type:
            table = {spec.cls: spec for spec in self.components.values()}
            object.__setattr__(self, "by_type", MappingProxyType(table))

    def get(self, key: str) -> ComponentSpec | None:
        return self.components.get(key)

    def __getitem__(self, key: str) -> ComponentSpec:
        return self.components[key]

    def __contains__(self, key: object) -> bool:
        return key in self.components

    def keys(self) -> list[str]:
        return list(self.components)

    def spec_for(self, component: Any) -> ComponentSpec | None:
        return self.by_type.get(type(component))

    def order(self, key: str) -> int:
        """Where a table goes among an entity's tables when written: the schema's order."""
        position = self._positions().get(key)
        return len(self.components) if position is None else position

    def _positions(self) -> dict[str, int]:
        cached = self.__dict__.get("_position_cache")
        if cached is None:
            cached = {key: i for i, key in enumerate(self.components)}
            object.__setattr__(self, "_position_cache", cached)
        return cached

    def with_components(
        self, specs: Mapping[str, ComponentSpec], unusable: Mapping[str, str] | None = None
    ) -> Schema:
        """This vocabulary plus ``specs`` (a plugin's table never replaces a built-in)."""
        merged = dict(self.components)
        for key, spec in specs.items():
            merged.setdefault(key, spec)
        return Schema(MappingProxyType(merged), MappingProxyType(dict(unusable or {})))


BUILTIN = Schema()
