"""session_monitor's terminal (hrc_tool.ros.session_nodes.Console): event lines, the progress line, the summary."""

from __future__ import annotations

import io

from hrc_tool.ros.session_nodes import Console, progress_text


def test_plain_output_has_event_lines_and_a_progress_line_every_period() -> None:
    out = io.StringIO()
    console = Console(out, tty=False, every_s=10.0)
    console.progress(0.0, "p0")
    console.event(3.25, "human started 'fasten 4 screws' on wp1")
    console.progress(5.0, "p5")        # 5 s after the last progress line: not yet
    console.progress(10.0, "p10")
    console.progress(19.9, "p19")
    console.progress(20.0, "p20")
    console.summary("TABLE")
    assert out.getvalue() == (
        "[   0.0 s] p0\n"
        "[   3.2 s] human started 'fasten 4 screws' on wp1\n"
        "[  10.0 s] p10\n"
        "[  20.0 s] p20\n"
        "\nTABLE\n"
    )


def test_tty_output_redraws_one_progress_line_and_erases_it_before_an_event() -> None:
    out = io.StringIO()
    console = Console(out, tty=True)
    console.progress(1.0, "a")
    console.progress(1.1, "b")
    console.event(1.2, "e")
    console.event(1.3, "f")            # no progress line shown: nothing to erase
    console.progress(1.4, "c")
    console.summary("T")
    erase = "\r\x1b[K"
    assert out.getvalue() == (
        f"{erase}[   1.0 s] a{erase}[   1.1 s] b"
        f"{erase}[   1.2 s] e\n"
        "[   1.3 s] f\n"
        f"{erase}[   1.4 s] c"
        f"{erase}\nT\n"
    )


def test_progress_text_counts_wps_done() -> None:
    assert progress_text(2, 1, 4, 41.4) == "-- WPs done: human 2/4, robot 1/4 (sim time; 41 s of wall time)"
