"""The command line: ``python -m game [play|render|pick] ...``."""

from __future__ import annotations

import argparse
import logging
import math
import signal
import sys
from collections.abc import Callable, Sequence
from pathlib import Path
from types import FrameType

from engine.atomic_write import save_image
from engine.errors import TarnError, WriteError
from engine.input_script import parse_screenshot_at
from engine.queries import RayMask
from engine.render.debug_views import DEBUG_VIEWS
from engine.resources.input_policy import default_limits, over_limit
from game import demo, paths, play
from game.pick import CORNER, pick_report
from game.signals import stop_at_once_on_signals
from game.still import StillOptions, render_still

log = logging.getLogger("game")

COMMANDS = ("play", "render", "pick")
# The largest magnitude a number on the command line may have: what the scene format
# allows (engine.fields.MAX_MAGNITUDE), well inside float32's range.
MAX_MAGNITUDE = 1e30
EXIT_SIGINT = 128 + signal.SIGINT  # 130, as shells report Ctrl-C
EXIT_SIGTERM = 128 + signal.SIGTERM  # 143


class Terminated(BaseException):
    """SIGTERM, raised like KeyboardInterrupt so every ``finally`` releases what it holds."""


def finite_float(text: str) -> float:
    """A finite float no larger than MAX_MAGNITUDE; inf and nan would break every matrix."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not math.isfinite(value) or abs(value) > MAX_MAGNITUDE:
        raise argparse.ArgumentTypeError(
            f"expected a finite number no larger than 1e30, got {text!r}"
        )
    return value


def parse_size(text: str) -> tuple[int, int]:
    try:
        w, h = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise argparse.ArgumentTypeError(f"size must look like 1280x720, got {text!r}") from None
    if not (16 <= w <= 8192 and 16 <= h <= 8192):
        raise argparse.ArgumentTypeError(f"size must be 16..8192 on each side, got {text!r}")
    return w, h


def check_render_pixels(size: tuple[int, int]) -> None:
    """Refuse a render target over the pixel budget before a framebuffer is made: 8192 x
    8192 took 1.8 GB and 15 s (colour, depth, the passes' own targets, the read-back).

    A limit, not a syntax error: one ``error:`` line and exit 1, like a file over its cap.
    """
    width, height = size
    limits = default_limits()
    if width * height > limits.max_render_pixels:
        what = f"--size {width}x{height}"
        raise TarnError(over_limit(what, width * height, "max_render_pixels", limits, "pixels"))


def parse_vec3(text: str) -> tuple[float, float, float]:
    parts = text.split(",")
    if len(parts) != 3:
        raise argparse.ArgumentTypeError(f"expected X,Y,Z (three numbers), got {text!r}")
    try:
        x, y, z = (finite_float(v) for v in parts)
    except argparse.ArgumentTypeError:
        raise argparse.ArgumentTypeError(
            f"expected X,Y,Z (three finite numbers), got {text!r}"
        ) from None
    return x, y, z


def parse_msaa(text: str) -> int:
    try:
        samples = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"--msaa needs a whole number, got {text!r}") from None
    if not 1 <= samples <= 16:
        raise argparse.ArgumentTypeError(f"--msaa must be 1 (off) to 16, got {samples}")
    return samples


def add_msaa_option(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--msaa",
        type=parse_msaa,
        default=None,
        metavar="N",
        help="anti-alias with N samples a pixel, 1 = off; more than the driver offers "
        "gives its most (default: the scene's antialiasing table, else 4 on a GPU and 1 "
        "on a CPU renderer such as llvmpipe)",
    )


def parse_passes(text: str) -> list[str]:
    names = [n.strip() for n in text.split(",") if n.strip()]
    if not names:
        raise argparse.ArgumentTypeError("--passes needs at least one pass name")
    return names


def add_camera_options(parser: argparse.ArgumentParser) -> None:
    """The camera fields a run may change; each left out keeps the scene's own."""
    start = demo.CameraStart()
    x, y, z = (f"{v:g}" for v in start.position)
    parser.add_argument(
        "--camera-pos",
        type=parse_vec3,
        default=None,
        metavar="X,Y,Z",
        help=f"put the camera at this point (default: the scene's camera; {x},{y},{z} in the demo)",
    )
    parser.add_argument(
        "--yaw",
        type=finite_float,
        default=None,
        metavar="DEG",
        help="turn the camera left by DEG degrees about +Y; 0 looks down -Z "
        f"(default: the scene's camera; {start.yaw:g} in the demo)",
    )
    parser.add_argument(
        "--pitch",
        type=finite_float,
        default=None,
        metavar="DEG",
        help="tilt the camera up by DEG degrees, -90 to 90 "
        f"(default: the scene's camera; {start.pitch:g} in the demo)",
    )
    parser.add_argument(
        "--fov",
        type=finite_float,
        default=None,
        metavar="DEG",
        help="vertical field of view in degrees, 1 to 179 "
        f"(default: the scene's camera; {start.fov:g} in the demo)",
    )


def add_size_option(parser: argparse.ArgumentParser, what: str) -> None:
    parser.add_argument(
        "--size",
        type=parse_size,
        default=(1280, 720),
        metavar="WxH",
        help=f"{what} in pixels, 16 to 8192 a side and at most 8 Mpx, such as 4096x2048 "
        "(TARN_LIMIT_MAX_RENDER_PIXELS raises it) (default: 1280x720)",
    )


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="python -m game",
        description="The Tarn demo level: play it in a window (the default) or render a still.",
    )
    parser.add_argument(
        "-v",
        "--verbose",
        action="store_true",
        help="log debug messages too, and the traceback of an unexpected error (default: off)",
    )
    sub = parser.add_subparsers(dest="command")

    window = sub.add_parser(
        "play",
        help="play a scene in a window (the default command)",
        description="Play a scene in a window; with no display, render a still instead.",
    )
    add_size_option(window, "window size")
    window.add_argument(
        "--fullscreen", action="store_true", help="fill the screen (default: a window)"
    )
    window.add_argument(
        "--no-vsync",
        action="store_true",
        help="draw frames as fast as possible instead of at the display's refresh rate "
        "(default: vsync on)",
    )
    window.add_argument(
        "--frames",
        type=parse_frames,
        default=None,
        metavar="N",
        help="quit after N frames (default: play until you quit)",
    )
    add_camera_options(window)
    add_msaa_option(window)
    add_shaders_option(window)
    add_scene_option(window)
    window.add_argument(
        "--no-hot-reload",
        action="store_true",
        help="do not watch shaders, textures and the scene file for changes "
        "(default: watch them and reload on save)",
    )
    window.add_argument(
        "--input-script",
        type=Path,
        default=None,
        metavar="FILE",
        help="play the timed key, mouse and text events of FILE (TOML) at its fixed step, "
        "so the run is the same every time (default: none)",
    )
    window.add_argument(
        "--screenshot-at",
        type=screenshot_at,
        action="append",
        default=[],
        metavar="N:PATH",
        help="save frame N (from 1) to PATH; may be given again (default: none)",
    )
    window.add_argument(
        "--headless",
        action="store_true",
        help="play with no window (EGL): only a script's events arrive; implied by "
        "--input-script where there is no display (default: a window)",
    )

    render = sub.add_parser(
        "render",
        help="render one frame headless and write a PNG",
        description="Render one frame of a scene headless (EGL, no display needed) to a PNG.",
    )
    render.add_argument(
        "--out",
        type=Path,
        default=Path("shot.png"),
        metavar="PATH",
        help="image file to write; its suffix picks the format (default: shot.png)",
    )
    add_size_option(render, "image size")
    add_camera_options(render)
    render.add_argument(
        "--time",
        type=finite_float,
        default=0.0,
        metavar="SECONDS",
        help="scene time to render at, which sets how far the water has flowed (default: 0)",
    )
    render.add_argument(
        "--passes",
        type=parse_passes,
        default=None,
        metavar="A,B",
        help="render only these passes, in pipeline order (default: all of the scene's)",
    )
    render.add_argument(
        "--debug-view",
        choices=DEBUG_VIEWS,
        default="lit",
        metavar="NAME",
        help="render a debug view: " + ", ".join(DEBUG_VIEWS) + " (default: lit, the game's "
        "picture; F4 cycles them while playing)",
    )
    render.add_argument(
        "--skybox",
        type=Path,
        default=None,
        metavar="DIR",
        help=(
            "a downloaded skybox pack: a folder of six faces named px/nx/py/ny/pz/nz, "
            "posx/negx/..., right/left/top/bottom/front/back, west/east/up/down/south/north "
            "or *_rt/_lf/_up/_dn/_bk/_ft (any image suffix, any case), or named by a "
            "cubemap.toml in it; replaces the "
            "sky and its reflections (default: the scene's own sky)"
        ),
    )
    add_msaa_option(render)
    add_shaders_option(render)
    add_scene_option(render)
    add_pick_command(sub)
    return parser


def parse_pixel(text: str) -> tuple[int, int]:
    try:
        x, y = (int(v) for v in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"--at needs X,Y (two whole numbers of pixels), got {text!r}"
        ) from None
    return x, y


def add_pick_command(sub: argparse._SubParsersAction) -> None:
    pick = sub.add_parser(
        "pick",
        help="print the entity drawn at one pixel, its world point and normal",
        description="Cast the ray through one pixel of a scene's view (as render would draw "
        "it) and print the entity it hits, the world point and the surface normal, or that "
        "it hits the sky. Nothing is drawn.",
    )
    pick.add_argument(
        "--at",
        type=parse_pixel,
        required=True,
        metavar="X,Y",
        help=f"the pixel, {CORNER} as in OpenGL and pyglet's mouse events, y up; an image "
        "row counted from the top is y = height - 1 - row",
    )
    add_size_option(pick, "view size")
    add_camera_options(pick)
    pick.add_argument(
        "--time",
        type=finite_float,
        default=0.0,
        metavar="SECONDS",
        help="scene time, which sets where swaying models are (default: 0)",
    )
    pick.add_argument(
        "--water",
        action="store_true",
        help="stop at water surfaces too (default: see through them to what lies below)",
    )
    add_shaders_option(pick)
    add_scene_option(pick)


def add_scene_option(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--scene",
        type=Path,
        default=None,
        metavar="PATH",
        help="scene file to load (default: game/levels/demo.toml)",
    )


def camera_changes(args: argparse.Namespace) -> dict[str, object]:
    """The camera fields given on the command line; the others stay as the scene has them."""
    if args.pitch is not None and not -90.0 <= args.pitch <= 90.0:
        raise TarnError(f"--pitch must be within -90..90 degrees, got {args.pitch}")
    if args.fov is not None and not 1.0 <= args.fov <= 179.0:
        raise TarnError(f"--fov must be within 1..179 degrees, got {args.fov}")
    given = {"position": args.camera_pos, "yaw": args.yaw, "pitch": args.pitch, "fov": args.fov}
    return {key: value for key, value in given.items() if value is not None}


def add_shaders_option(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--shaders",
        type=Path,
        default=None,
        metavar="DIR",
        help="folder of shader sources to use instead of the built-in ones, such as a copy "
        "to edit while playing (default: the shaders/ folder of this project)",
    )


def shader_roots(args: argparse.Namespace) -> tuple[Path, ...]:
    """The ``--shaders`` folder, checked, or the built-in one."""
    if args.shaders is None:
        return (paths.SHADERS,)
    if not args.shaders.is_dir():
        raise TarnError(f"--shaders {args.shaders}: not a folder")
    return (args.shaders,)


def parse_frames(text: str) -> int:
    try:
        frames = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"--frames needs a whole number, got {text!r}") from None
    if frames < 1:
        raise argparse.ArgumentTypeError(f"--frames must be at least 1, got {frames}")
    return frames


def screenshot_at(text: str) -> tuple[int, Path]:
    try:
        return parse_screenshot_at(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(f"--screenshot-at: {exc}") from None


def run_play(args: argparse.Namespace) -> int:
    options = play.PlayOptions(
        input_script=args.input_script,
        screenshots_at=list(args.screenshot_at),
        headless=args.headless,
        size=args.size,
        fullscreen=args.fullscreen,
        vsync=not args.no_vsync,
        frames=args.frames,
        camera_changes=camera_changes(args),
        scene=args.scene,
        hot_reload=not args.no_hot_reload,
        shader_roots=shader_roots(args),
        msaa=args.msaa,
    )
    return play.run_play(options)


def with_default_command(argv: Sequence[str]) -> list[str]:
    """Insert ``play`` when no command is named: ``python -m game --size 640x360`` plays."""
    args = list(argv)
    if any(a in ("-h", "--help") for a in args) or any(a in COMMANDS for a in args):
        return args
    leading = [a for a in args if a in ("-v", "--verbose")]
    return leading + ["play"] + [a for a in args if a not in ("-v", "--verbose")]


def run_render(args: argparse.Namespace) -> int:
    options = StillOptions(
        size=args.size,
        camera_changes=camera_changes(args),
        scene=args.scene,
        time=args.time,
        passes=args.passes,
        skybox_dir=args.skybox,
        shader_roots=shader_roots(args),
        msaa=args.msaa,
        debug_view=args.debug_view,
    )
    image = render_still(options)
    try:  # atomically: a failed write keeps any old file at --out whole
        save_image(image, args.out)
    except WriteError as exc:  # an unknown suffix, a full disk, a folder we cannot write
        raise TarnError(f"--out {args.out}: cannot write the image ({exc.reason})") from None
    except ValueError as exc:  # Pillow refusing the image for that format
        raise TarnError(f"--out {args.out}: cannot write the image ({exc})") from None
    print(f"wrote {args.out} ({options.size[0]}x{options.size[1]})")
    return 0


def run_pick(args: argparse.Namespace) -> int:
    x, y = args.at
    width, height = args.size
    if not (0 <= x < width and 0 <= y < height):
        raise TarnError(f"--at {x},{y} lies outside the {width}x{height} view ({CORNER})")
    options = StillOptions(
        size=args.size,
        camera_changes=camera_changes(args),
        scene=args.scene,
        time=args.time,
        shader_roots=shader_roots(args),
    )
    mask = RayMask.ALL if args.water else RayMask.SOLID
    print(pick_report(options, x, y, mask))
    return 0


def _terminate(signum: int, frame: FrameType | None) -> None:
    raise Terminated()


def main(argv: Sequence[str] | None = None) -> int:
    """Run a command; the exit status is 0, 1 (an error), 2 (usage), 130 or 143 (signals).

    SIGTERM unwinds like Ctrl-C, so GL objects and the window are released either way; a
    running window turns both into a clean quit after the frame (see ``App.run``). Ctrl-C
    raises KeyboardInterrupt here whatever handler ``python -m game`` set for start-up.
    """
    previous = _install(signal.SIGTERM, _terminate)
    previous_int = _install(signal.SIGINT, signal.default_int_handler)
    try:
        return _main(argv)
    except KeyboardInterrupt:
        stop_at_once_on_signals()  # everything is released: a second Ctrl-C stops now
        print("interrupted (SIGINT): stopped cleanly", file=sys.stderr)
        return EXIT_SIGINT
    except Terminated:
        stop_at_once_on_signals()
        print("terminated (SIGTERM): stopped cleanly", file=sys.stderr)
        return EXIT_SIGTERM
    finally:
        _install(signal.SIGINT, previous_int)
        _install(signal.SIGTERM, previous)


def _install(signum: int, handler: Callable | int | None) -> Callable | int | None:
    """Set a signal handler where Python allows it (the main thread); returns the old one."""
    if handler is None:
        return None
    try:
        return signal.signal(signum, handler)
    except ValueError:  # not the main thread (a test calling main): leave signals alone
        return None


def _main(argv: Sequence[str] | None) -> int:
    parser = build_parser()
    args = parser.parse_args(with_default_command(sys.argv[1:] if argv is None else argv))
    logging.basicConfig(
        level=logging.DEBUG if args.verbose else logging.INFO, format="%(levelname)s %(message)s"
    )
    logging.getLogger("PIL").setLevel(logging.INFO)  # -v is for our logs, not PNG chunk traces
    try:
        if args.command in COMMANDS:
            check_render_pixels(args.size)
        if args.command == "play":
            return run_play(args)
        if args.command == "render":
            return run_render(args)
        if args.command == "pick":
            return run_pick(args)
        parser.print_help()
        return 2
    except TarnError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 1
    except Exception as exc:  # a bug, or a library error nobody turned into ours
        log.debug("unexpected error", exc_info=True)
        hint = "" if args.verbose else " (run with -v for the traceback)"
        print(f"error: unexpected {type(exc).__name__}: {exc}{hint}", file=sys.stderr)
        return 1
