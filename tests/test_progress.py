"""Progress lines: stderr only, rate-limited, ETA, quiet mode."""

import io

import pytest

from nibble_drake.progress import Progress, format_seconds


class Clock:
    def __init__(self):
        self.now = 100.0

    def __call__(self):
        return self.now


def test_never_writes_to_stdout(capsys, monkeypatch):
    monkeypatch.delenv("NIBBLE_DRAKE_QUIET", raising=False)
    clock = Clock()
    with Progress(4, "sweep", clock=clock, min_interval_s=0.0) as p:
        for _ in range(4):
            clock.now += 1.0
            p.update()
    # even when handed stdout explicitly
    with Progress(2, "explicit", stream=__import__("sys").stdout, clock=clock) as p:
        p.update(2)
    out, err = capsys.readouterr()
    assert out == ""
    lines = err.splitlines()
    assert lines[0].startswith("sweep: 1/4 (25%)")
    assert "ETA 3.0 s" in lines[0]  # 1 s per item, 3 left
    assert lines[-2].startswith("sweep: 4/4 (100%)") and "ETA 0.0 s" in lines[-2]
    assert lines[-1].startswith("explicit: 2/2")
    assert len(lines) == 5  # no repeated final line


def test_rate_limited_one_line_per_interval(monkeypatch):
    monkeypatch.delenv("NIBBLE_DRAKE_QUIET", raising=False)
    clock, stream = Clock(), io.StringIO()
    p = Progress(1000, "cases", stream=stream, clock=clock, min_interval_s=1.0)
    for _ in range(1000):
        clock.now += 0.01  # 10 s in total
        p.update()
    p.close()
    raw = stream.getvalue()
    lines = raw.splitlines()
    # first update, then about one per second, then the final line
    assert 10 <= len(lines) <= 12
    # each write is one whole line: newline-terminated, no carriage returns, no two
    # lines run together (measured: 11 lines, 11 newlines, one "cases:" per line)
    assert raw.endswith("\n") and raw.count("\n") == len(lines) and "\r" not in raw
    assert all(line.startswith("cases: ") and line.count("cases:") == 1 for line in lines)
    # one line per 1 s interval = per 100 items at 0.01 s each (measured steps: all 100)
    done = [int(line.split()[1].split("/")[0]) for line in lines]
    assert all(99 <= b - a <= 101 for a, b in zip(done[:-2], done[1:-1], strict=True))
    assert lines[-1].startswith("cases: 1000/1000 (100%), 10 s elapsed")


def test_quiet_environment_silences(monkeypatch):
    monkeypatch.setenv("NIBBLE_DRAKE_QUIET", "1")
    stream = io.StringIO()
    with Progress(3, "quiet", stream=stream) as p:
        p.update(3)
    assert stream.getvalue() == "" and p.lines_written == 0


def test_unknown_total_has_no_eta(monkeypatch):
    monkeypatch.delenv("NIBBLE_DRAKE_QUIET", raising=False)
    stream = io.StringIO()
    with Progress(None, "open-ended", stream=stream, clock=Clock()) as p:
        p.update()
    assert "ETA" not in stream.getvalue() and "open-ended: 1," in stream.getvalue()


@pytest.mark.parametrize("seconds,text", [(3.14159, "3.1 s"), (42, "42 s"),
                                          (200, "3 min 20 s"), (7500, "2 h 05 min"),
                                          (float("nan"), "?")])
def test_format_seconds(seconds, text):
    assert format_seconds(seconds) == text
