"""granstab.progress: plain periodic lines on a non-terminal stream (fake
clock, no sleeps), a tqdm bar on a terminal, nothing when disabled; time-left
estimates against the analytic case of a constant rate; Stages' numbering and
overall time left; the bar as AQSRun uses it."""

import io
import re

import pytest
from tqdm import tqdm

from granstab.progress import Progress, Stages, format_seconds, progress_bar


class Clock:
    """A fake monotonic clock: advanced by hand."""

    def __init__(self):
        self.t = 1000.0

    def __call__(self):
        return self.t


class Terminal(io.StringIO):
    def isatty(self):
        return True


def lines(stream) -> list[str]:
    return [ln for ln in stream.getvalue().splitlines() if ln]


def test_periodic_lines_with_counts_and_time_left():
    clock, out = Clock(), io.StringIO()
    step_seconds, every, total = 7.0, 30.0, 100
    with Progress(total, "work", stream=out, every=every, clock=clock) as p:
        for _ in range(total):
            clock.t += step_seconds
            p.update(1, postfix="x=1")
    got = lines(out)
    # a line on the first update at least `every` after the previous one: every 5th step (35 s), then the end
    periodic, final = got[:-1], got[-1]
    assert len(periodic) == total // 5
    for ln in periodic:
        m = re.fullmatch(r"work: step (\d+)/100 \((\d+) %\) in (.+), 7 s/step, ~(.+) left \| x=1", ln)
        assert m, ln
        done = int(m.group(1))
        assert done % 5 == 0 and int(m.group(2)) == done
        assert m.group(3) == format_seconds(done * step_seconds)
        assert m.group(4) == format_seconds((total - done) * step_seconds)
    assert final == f"work: step 100/100 (100 %) in {format_seconds(total * step_seconds)} (7 s/step) | x=1"


def test_at_most_one_line_per_interval_for_fast_steps():
    clock, out = Clock(), io.StringIO()
    p = Progress(10_000, "fast", stream=out, every=30.0, clock=clock)
    for _ in range(10_000):
        clock.t += 0.05  # 500 s in all
        p.update()
    p.close()
    p.close()  # idempotent: one final line
    got = lines(out)
    assert 500 // 30 - 1 <= len(got) - 1 <= 500 // 30
    assert got[-1].startswith("fast: step 10000/10000 (100 %) in 8 min 20 s (20 step/s)")


def test_time_left_decreases_to_zero():
    clock = Clock()
    p = Progress(20, "w", stream=io.StringIO(), clock=clock)
    assert p.remaining() != p.remaining()  # NaN before the first unit
    left = []
    for _ in range(20):
        clock.t += 3.0
        p.update()
        left.append(p.remaining())
    assert all(b < a for a, b in zip(left, left[1:]))
    assert left[-1] == 0.0
    assert left[0] == pytest.approx(19 * 3.0)


def test_resumed_bar_counts_only_its_own_units():
    clock = Clock()
    p = Progress(100, "resumed", stream=io.StringIO(), initial=40, clock=clock)
    for _ in range(10):
        clock.t += 2.0
        p.update()
    assert p.done == 50 and p.remaining() == pytest.approx(50 * 2.0)


def test_unknown_total_then_set_total():
    clock, out = Clock(), io.StringIO()
    p = Progress(None, "est", stream=out, every=10.0, clock=clock)
    clock.t += 11.0
    p.update(2)
    assert p.remaining() != p.remaining()
    assert lines(out)[-1] == "est: step 2 in 11 s, 5.5 s/step, ~? left"
    p.set_total(4)
    assert p.remaining() == pytest.approx(2 * 5.5)
    clock.t += 11.0
    p.update(2)
    assert p.remaining() == 0.0 and "step 4/4 (100 %)" in lines(out)[-1]


def test_disabled_writes_nothing():
    clock, out = Clock(), io.StringIO()
    st = Stages([("a", 10.0)], stream=out, enabled=False, every=1.0, clock=clock)
    st.say("hello")
    with st.stage("a"), st.bar(5, "x") as b:
        for _ in range(5):
            clock.t += 5.0
            b.update(1, postfix="p")
    with Progress(3, "y", stream=out, enabled=False, every=1.0, clock=clock) as p:
        clock.t += 5.0
        p.update(3)
    assert out.getvalue() == ""
    assert p.remaining() == 0.0 and st.seconds["a"] == pytest.approx(25.0)


def test_terminal_gets_a_tqdm_bar():
    term = Terminal()
    st = Stages([("a", 10.0)], stream=term)
    with st.stage("a"):
        b = st.bar(10, "bar", unit="step")
        assert isinstance(b._tqdm, tqdm)
        for _ in range(10):
            b.update(1, postfix="gamma=0.1")
        st.say("a message above the bar")
        b.close()
    text = term.getvalue()
    assert "\r" in text and "10/10" in text and "gamma=0.1" in text and "stage 1/1 bar" in text
    assert "a message above the bar\n" in text
    # a plain stream never gets a tqdm bar
    assert Progress(3, "plain", stream=io.StringIO())._tqdm is None


def test_stages_numbering_and_overall_time_left():
    clock, out = Clock(), io.StringIO()
    st = Stages([("first", 100.0), ("second", 50.0)], stream=out, every=1e9, clock=clock)
    assert st.remaining() == 150.0
    with st.stage("first"):
        assert st.remaining() == 150.0  # no bar yet: the plan
        clock.t += 20.0
        assert st.remaining() == 130.0
        b = st.bar(10, "steps")
        for _ in range(4):
            clock.t += 5.0
            b.update()
        assert st.remaining() == pytest.approx(6 * 5.0 + 50.0)  # the bar's own estimate, then the plan
        clock.t += 30.0
        b.update(6)
    with st.stage("second"):
        part = st.bar(2, "part", whole=False)
        clock.t += 1.0
        part.update()
        # a bar over part of the stage: at least what the stage's plan leaves
        assert st.remaining() == pytest.approx(49.0)
    with st.stage("extra"):  # not planned: counted, not estimated
        assert st.remaining() == 0.0
    assert st.seconds == pytest.approx({"first": 70.0, "second": 1.0, "extra": 0.0})
    got = lines(out)
    assert got[0] == "[    0.0 s] stage 1/2: first ... (estimated 1 min 40 s; all stages ~2 min 30 s left)"
    assert "[   70.0 s] stage 1/2 steps: step 10/10 (100 %) in 50 s (5 s/step)" in got
    assert "[   70.0 s] stage 1/2 done in 1 min 10 s: first" in got
    assert any(ln.endswith("stage 3/3: extra ...") for ln in got)


def test_failed_stage_is_reported_and_raises():
    clock, out = Clock(), io.StringIO()
    st = Stages([("boom", 1.0)], stream=out, clock=clock)
    with pytest.raises(RuntimeError, match="inside"), st.stage("boom"):
        clock.t += 2.0
        raise RuntimeError("inside")
    assert lines(out)[-1] == "[    2.0 s] stage 1/1 FAILED after 2.0 s: boom"
    assert st.seconds["boom"] == 2.0 and st.current is None


def test_progress_bar_argument():
    assert progress_bar(False, 10, "x") is None and progress_bar(None, 10, "x") is None
    import sys

    b = progress_bar(True, 10, "x", initial=3)
    assert isinstance(b, Progress) and b.stream is sys.stderr and b.done == 3
    b.enabled = False  # nothing on the test's stderr
    st = Stages(stream=io.StringIO())
    b = progress_bar(st, 5, "AQS")
    assert b.stages is st and b.stream is st.stream
    with pytest.raises(TypeError, match="progress"):
        progress_bar("yes", 10, "x")


@pytest.mark.parametrize(
    "kw, exc, name",
    [
        (dict(total=-1), ValueError, "total"),
        (dict(total=float("nan")), ValueError, "total"),
        (dict(total="10"), TypeError, "total"),
        (dict(every=0.0), ValueError, "every"),
        (dict(initial=-2), ValueError, "initial"),
        (dict(desc=3), TypeError, "desc"),
    ],
)
def test_bad_input(kw, exc, name):
    args = dict(total=10, desc="d")
    args.update(kw)
    with pytest.raises(exc, match=name):
        Progress(args.pop("total"), args.pop("desc"), stream=io.StringIO(), **args)
    with pytest.raises(ValueError, match="plan"):
        Stages([("a", -1.0)])
    with pytest.raises(TypeError, match="plan"):
        Stages(["a"])


def test_format_seconds():
    assert [format_seconds(x) for x in (0.04, 4.24, 12.4, 185, 7620, float("nan"))] == [
        "0.0 s",
        "4.2 s",
        "12 s",
        "3 min 05 s",
        "2 h 07 min",
        "?",
    ]


def test_aqs_run_steps_through_a_stage_bar(tmp_path):
    """The bar is a drop-in for AQSRun's (update(1), set_postfix_str, close):
    per-step lines in the stage's stream, the last one at the end."""
    from granstab.aqs import AQSRun, Protocol, Scene

    out = io.StringIO()
    st = Stages([("aqs", 1.0)], stream=out, every=1e-9)
    proto = Protocol(dgamma=1e-4, gamma_max=5e-4, spectrum="dense", bracket=False)
    with st.stage("aqs"):
        AQSRun(tmp_path / "r.h5", Scene(n=16, phi=0.86, seed=1), proto, progress=st).run()
    steps = [ln for ln in lines(out) if "stage 1/1 AQS: step" in ln]
    assert [re.search(r"step (\d)/5", ln).group(1) for ln in steps] == ["1", "2", "3", "4", "5", "5"]
    assert "(100 %) in" in steps[-1] and "gamma=0.000500" in steps[-1]
