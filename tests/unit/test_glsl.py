"""GLSL includes and mapping driver logs back to the file a person edited."""

from __future__ import annotations

from pathlib import Path

import pytest

from engine.errors import ShaderError
from engine.resources import glsl


def write(path: Path, text: str) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text)
    return path


def test_includes_are_inlined_once_with_a_line_map(tmp_path: Path):
    write(tmp_path / "include/a.glsl", "// a1\nfloat a() { return 1.0; }\n")
    write(tmp_path / "include/b.glsl", '#include "a.glsl"\nfloat b() { return a(); }\n')
    main = write(
        tmp_path / "x.frag",
        '#version 330 core\n#include "include/a.glsl"\n#include "include/b.glsl"\nvoid main(){}\n',
    )
    src = glsl.preprocess(main, [tmp_path])
    assert src.text.count("float a()") == 1
    lines = src.text.splitlines()
    assert lines[0] == "#version 330 core"
    assert src.origin(lines.index("float b() { return a(); }") + 1) == (
        (tmp_path / "include/b.glsl").resolve(),
        2,
    )
    assert src.origin(len(lines)) == (main.resolve(), 4)
    assert set(src.files) == {
        main.resolve(),
        (tmp_path / "include/a.glsl").resolve(),
        (tmp_path / "include/b.glsl").resolve(),
    }


def test_include_cycle_is_an_error(tmp_path: Path):
    write(tmp_path / "a.glsl", '#include "b.glsl"\n')
    write(tmp_path / "b.glsl", '#include "a.glsl"\n')
    main = write(tmp_path / "m.frag", '#version 330 core\n#include "a.glsl"\n')
    with pytest.raises(ShaderError, match=r"include cycle: .*a\.glsl -> .*b\.glsl -> .*a\.glsl"):
        glsl.preprocess(main, [tmp_path])


def test_missing_include_names_the_including_line(tmp_path: Path):
    main = write(tmp_path / "m.frag", '#version 330 core\n\n#include "gone.glsl"\n')
    with pytest.raises(ShaderError, match=r'm\.frag:3: #include "gone\.glsl" not found'):
        glsl.preprocess(main, [tmp_path])


@pytest.mark.parametrize(
    "log",
    [
        "0:3(5): error: syntax error, unexpected '}'",  # Mesa
        "0(3) : error C0000: syntax error, unexpected '}'",  # NVIDIA
        "ERROR: 0:3: '}' : syntax error",  # AMD, Intel
    ],
)
def test_driver_logs_map_through_includes(tmp_path: Path, log: str):
    inc = write(tmp_path / "inc.glsl", "float f() {\n  return 1.0\n}\n")
    main = write(tmp_path / "m.frag", '#version 330 core\n#include "inc.glsl"\n')
    src = glsl.preprocess(main, [tmp_path])
    message, where = glsl.map_log(log, src)
    assert where == [(str(inc.resolve()), 2)]
    assert message.startswith(f"{inc.resolve()}:2:")


# ---- #include stays inside the shader roots ---------------------------------------------


@pytest.mark.parametrize(
    ("include", "message"),
    [
        ("../secret.glsl", r"must not climb out of the shader roots"),
        ("include/../../secret.glsl", r"must not climb out of the shader roots"),
        ("/etc/passwd", r"must be relative to the shader roots"),
        ("C:/secret.glsl", r"must be relative to the shader roots"),
        ("..\\\\secret.glsl", r"must not climb out of the shader roots"),
    ],
    ids=["parent", "nested-parent", "absolute", "drive", "backslash"],
)
def test_an_include_cannot_name_a_file_outside_the_roots(tmp_path: Path, include, message):
    write(tmp_path / "secret.glsl", "float leaked() { return 1.0; }\n")
    roots = tmp_path / "shaders"
    main = write(roots / "m.frag", f'#version 330 core\n\n#include "{include}"\n')
    with pytest.raises(ShaderError, match=message) as caught:
        glsl.preprocess(main, [roots])
    assert str(caught.value).startswith(f"{main.resolve()}:3: ")
    assert caught.value.locations == [(str(main.resolve()), 3)]


def test_an_include_through_a_symlink_out_of_the_roots_is_refused(tmp_path: Path):
    outside = write(tmp_path / "outside/secret.glsl", "float leaked() { return 1.0; }\n")
    roots = tmp_path / "shaders"
    main = write(roots / "m.frag", '#version 330 core\n#include "link.glsl"\n')
    (roots / "link.glsl").symlink_to(outside)
    with pytest.raises(ShaderError, match=r"m\.frag:2: .*resolves to .*secret\.glsl, outside"):
        glsl.preprocess(main, [roots])


def test_a_symlink_inside_the_roots_is_fine(tmp_path: Path):
    roots = tmp_path / "shaders"
    real = write(roots / "include/real.glsl", "float f() { return 1.0; }\n")
    (roots / "alias.glsl").symlink_to(real)
    main = write(roots / "m.frag", '#version 330 core\n#include "alias.glsl"\n')
    assert "float f()" in glsl.preprocess(main, [roots]).text


def test_shader_sources_are_read_under_the_input_policy(tmp_path: Path):
    import os

    os.mkfifo(tmp_path / "pipe.glsl")
    main = write(tmp_path / "m.frag", '#version 330 core\n#include "pipe.glsl"\n')
    with pytest.raises(
        ShaderError, match=r"m\.frag:2: .*pipe\.glsl.*not a regular file \(a FIFO\)"
    ):
        glsl.preprocess(main, [tmp_path])
    big = tmp_path / "big.frag"
    with open(big, "wb") as stream:
        stream.truncate(2 * 1024 * 1024)
    with pytest.raises(ShaderError, match=r"big\.frag.*over the 1 MiB limit"):
        glsl.preprocess(big, [tmp_path])
    latin = tmp_path / "latin.frag"
    latin.write_bytes(b"#version 330 core\n// caf\xe9\n")
    with pytest.raises(ShaderError, match=r"latin\.frag:2: shader source is not UTF-8"):
        glsl.preprocess(latin, [tmp_path])


# ---- #include depth ---------------------------------------------------------------------


def include_chain(folder: Path, depth: int) -> Path:
    """``m.frag`` including ``c1.glsl``, which includes ``c2.glsl``... ``depth`` files in all."""
    for number in range(1, depth):
        last = number == depth - 1
        body = "float f() { return 1.0; }\n" if last else f'#include "c{number + 1}.glsl"\n'
        write(folder / f"c{number}.glsl", body)
    return write(folder / "m.frag", '#version 330 core\n#include "c1.glsl"\nvoid main(){}\n')


def test_an_include_chain_as_deep_as_the_limit_is_read(tmp_path: Path):
    main = include_chain(tmp_path, glsl.MAX_INCLUDE_DEPTH)
    source = glsl.preprocess(main, [tmp_path])
    assert len(source.files) == glsl.MAX_INCLUDE_DEPTH
    assert "float f()" in source.text


@pytest.mark.parametrize("depth", [glsl.MAX_INCLUDE_DEPTH + 1, 3000])
def test_an_include_chain_past_the_limit_names_the_chain(tmp_path: Path, depth: int):
    """Not Python's RecursionError naming no file: the line that goes too deep, the chain
    from the main file to it, and every file read so far for the hot reloader to watch."""
    main = include_chain(tmp_path, depth)
    limit = glsl.MAX_INCLUDE_DEPTH
    with pytest.raises(ShaderError) as caught:
        glsl.preprocess(main, [tmp_path])
    message = str(caught.value)
    assert "\n" not in message
    last = tmp_path / f"c{limit - 1}.glsl"
    assert message.startswith(f"{last.resolve()}:1: #include nested deeper than {limit} files: ")
    assert f"{main.resolve()} -> {(tmp_path / 'c1.glsl').resolve()}" in message
    assert message.endswith(f"{last.resolve()} -> {(tmp_path / f'c{limit}.glsl').resolve()}")
    assert f"... ({limit + 1 - 6} more)" in message
    assert caught.value.locations == [(str(last.resolve()), 1)]
    assert len(caught.value.files) == limit
