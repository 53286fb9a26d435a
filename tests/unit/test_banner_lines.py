"""The banner's text: a headline, messages wrapped to the width, long lists cut with a count."""

from __future__ import annotations

from engine.render.passes.error_banner import HEADLINE, banner_lines


def test_messages_are_wrapped_to_the_columns_with_continuation_indent() -> None:
    message = "skybox.frag:5: error: syntax error, unexpected ';', expecting '{' or something"
    lines = banner_lines([message], columns=40)
    assert " ".join(lines).startswith(HEADLINE[:20])
    assert all(len(line) <= 40 for line in lines)
    body = lines[len(banner_lines([], columns=40)) :]
    assert body[0].startswith("skybox.frag:5: error:")
    assert all(line.startswith("    ") for line in body[1:])
    assert "".join(part.strip() + " " for part in body).split() == message.split()


def test_several_messages_and_multi_line_messages_each_start_a_line() -> None:
    lines = banner_lines(["a.frag:1: first\na.frag:2: second", "b.vert:3: third"], columns=200)
    assert lines[1:] == ["a.frag:1: first", "a.frag:2: second", "b.vert:3: third"]


def test_too_many_lines_are_cut_with_a_count_of_what_is_hidden() -> None:
    messages = [f"x.frag:{n}: error {n}" for n in range(1, 31)]
    lines = banner_lines(messages, columns=200, max_lines=6)
    assert len(lines) == 6
    assert lines[-1] == "... and 26 more lines (see the log)"
    assert lines[1:5] == messages[:4]
