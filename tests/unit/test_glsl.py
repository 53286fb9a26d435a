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
