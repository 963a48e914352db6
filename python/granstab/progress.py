"""Progress of long computations, for a person at a terminal and for a log.

On a terminal a tqdm bar (done/total, rate, time left); on any other stream
(a log file, CI) a plain line at most every `every` seconds and one when the
bar closes, each with done/total, the rate and the estimated time left;
nothing when disabled.

* `Progress`: one bar. It is also what `progress_bar` hands to a long loop
  (AQSRun, dynamics.follow): `update(1)`, `set_postfix_str`, `close()`, as
  the tqdm bar it replaces.
* `Stages`: named stages run in order (`granstab reproduce`), each announced
  as "stage i/n" with an overall time left: the open bar's own estimate for
  the current stage plus the planned seconds of the stages still to come.
  Its `say` prints messages between (or above) the bars.
* `progress_bar(progress, total, desc)`: what a `progress=` argument means:
  False/None (no bar), True (a bar on stderr), or a Stages (a bar of its
  current stage, on its stream).

Time left is (total - done) times the mean time per unit since the bar was
opened (units counted from `initial`, so a resumed run is not credited with
the work of the run before it).
"""

from __future__ import annotations

import math
import numbers
import sys
import time

from ._arrays import real_number
from .errors import InvalidInput

__all__ = ["Progress", "Stages", "format_seconds", "progress_bar"]

EVERY = 30.0  # seconds between plain lines


def format_seconds(seconds: float) -> str:
    """4.2 s, 12 s, 3 min 05 s, 2 h 07 min; '?' when unknown (NaN or inf)."""
    if not math.isfinite(seconds):
        return "?"
    if seconds < 9.95:
        return f"{max(seconds, 0.0):.1f} s"
    s = int(round(seconds))
    if s < 60:
        return f"{s} s"
    if s < 3600:
        return f"{s // 60} min {s % 60:02d} s"
    return f"{s // 3600} h {s % 3600 // 60:02d} min"


def _is_terminal(stream) -> bool:
    try:
        return bool(stream.isatty())
    except (AttributeError, ValueError, OSError):  # no isatty, or a closed file
        return False


def _amount(x) -> str:
    """A count or a rate: whole numbers from 100 on, else 3 significant digits."""
    if isinstance(x, numbers.Integral):
        return str(int(x))
    return f"{x:.0f}" if abs(x) >= 100 else f"{x:.3g}"


def _amount_arg(name: str, value, none: bool = False):
    """A count of units (int, or float for e.g. time units) >= 0; None allowed if `none`."""
    if value is None and none:
        return None
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise InvalidInput(f"{name}: expected a number{' or None' if none else ''}, got {type(value).__name__}")
    if not math.isfinite(value) or value < 0:
        raise InvalidInput(f"{name}: must be a finite number >= 0, got {value!r}")
    return int(value) if isinstance(value, numbers.Integral) else float(value)


def _every(every) -> float:
    return real_number("every", every, positive=True)


class Progress:
    """A progress bar of `total` units (None: unknown until set_total).

    stream: where it goes (default sys.stderr); a terminal gets a tqdm bar,
    anything else plain lines: at most one every `every` seconds (on the
    update that passes that mark) and one at close(). enabled=False: no
    output at all (the counting still works). initial: units already done
    (a resumed run). stages: the Stages this bar belongs to (its lines then
    carry "stage i/n" and the overall time left); whole=False: the bar
    covers only part of its stage. clock: seconds, monotonic (tests pass a
    fake one). Use as a context manager, or call close()."""

    def __init__(
        self,
        total,
        desc: str,
        unit: str = "step",
        stream=None,
        enabled: bool = True,
        every: float = EVERY,
        initial=0,
        stages: Stages | None = None,
        whole: bool = True,
        clock=time.monotonic,
    ):
        if not isinstance(desc, str) or not isinstance(unit, str) or not unit:
            raise InvalidInput(f"desc, unit: expected strings (unit non-empty), got {desc!r}, {unit!r}")
        self.total = _amount_arg("total", total, none=True)
        self.desc, self.unit = desc, unit
        self.every = _every(every)
        self.initial = self.done = _amount_arg("initial", initial)
        self.postfix = ""
        self.enabled = bool(enabled)
        self.stream = sys.stderr if stream is None else stream
        self.stages, self.whole = stages, bool(whole)
        self.clock = clock
        self.t0 = self.last_line = self._last_overall = clock()
        self.closed = False
        self._tqdm = None
        if self.enabled and _is_terminal(self.stream):
            from tqdm import tqdm

            self._tqdm = tqdm(
                total=self.total,
                initial=self.initial,
                desc=self._label(),
                unit=unit,
                file=self.stream,
                dynamic_ncols=True,
                leave=True,
                smoothing=0,
            )  # mean rate, as below

    # ---------------------------------------------------------- estimates
    def elapsed(self) -> float:
        return self.clock() - self.t0

    def seconds_per_unit(self) -> float:
        """Mean seconds per unit since the bar opened (NaN before the first unit)."""
        n = self.done - self.initial
        return self.elapsed() / n if n > 0 else float("nan")

    def remaining(self) -> float:
        """Estimated seconds left: 0 when done, NaN when unknown (no total, or nothing done yet)."""
        if self.total is None:
            return float("nan")
        if self.done >= self.total:
            return 0.0
        return (self.total - self.done) * self.seconds_per_unit()

    # ------------------------------------------------------------ updates
    def update(self, n=1, postfix: str | None = None):
        """n more units done; postfix (e.g. the current strain) shown after the counts."""
        self.done += n
        if postfix is not None:
            self.postfix = postfix
        if not self.enabled or self.closed:
            return
        now = self.clock()
        if self._tqdm is not None:
            overall = self.stages is not None and self.stages.planned and now - self._last_overall >= 1.0
            if postfix is not None or overall:
                self._last_overall = now if overall else self._last_overall
                self._tqdm.set_postfix_str(self._postfix_text(), refresh=False)
            self._tqdm.update(n)
            return
        if now - self.last_line >= self.every:
            self.last_line = now
            self._write(self._line())

    def set_postfix_str(self, s: str = "", refresh: bool = True):
        """tqdm's name: the text shown after the counts."""
        self.postfix = str(s)
        if self._tqdm is not None and self.enabled and not self.closed:
            self._tqdm.set_postfix_str(self._postfix_text(), refresh=refresh)

    def set_total(self, total):
        """A stage whose length was only estimated: its new total."""
        self.total = _amount_arg("total", total, none=True)
        if self._tqdm is not None:
            self._tqdm.total = self.total
            self._tqdm.refresh()

    def close(self):
        """End of the bar: the tqdm bar closed, or the final plain line."""
        if self.closed:
            return
        self.closed = True
        if not self.enabled:
            return
        if self._tqdm is not None:
            self._tqdm.close()
        else:
            self._write(self._final_line())

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
        return False

    # ------------------------------------------------------------- text
    def _label(self) -> str:
        return self.stages.label(self.desc) if self.stages is not None else self.desc

    def _counts(self) -> str:
        if self.total is None:
            return f"{self.unit} {_amount(self.done)}"
        pct = f" ({100.0 * self.done / self.total:.0f} %)" if self.total else ""
        return f"{self.unit} {_amount(self.done)}/{_amount(self.total)}{pct}"

    def _rate(self) -> str:
        spu = self.seconds_per_unit()
        if not math.isfinite(spu):
            return ""
        return f"{_amount(spu)} s/{self.unit}" if spu >= 1 or spu == 0 else f"{_amount(1.0 / spu)} {self.unit}/s"

    def _overall(self) -> str:
        if self.stages is None or not self.stages.planned:
            return ""
        return f"all stages ~{format_seconds(self.stages.remaining(self))} left"

    def _postfix_text(self) -> str:
        """On a terminal: the postfix and the overall time left (tqdm shows the stage's)."""
        return ", ".join(p for p in (self.postfix, self._overall()) if p)

    def _line(self) -> str:
        parts = [
            f"{self._counts()} in {format_seconds(self.elapsed())}",
            self._rate(),
            f"~{format_seconds(self.remaining())} left",
            self._overall(),
        ]
        text = f"{self._label()}: " + ", ".join(p for p in parts if p)
        return text + (f" | {self.postfix}" if self.postfix else "")

    def _final_line(self) -> str:
        rate = self._rate()
        text = f"{self._label()}: {self._counts()} in {format_seconds(self.elapsed())}" + (f" ({rate})" if rate else "")
        return text + (f" | {self.postfix}" if self.postfix else "")

    def _write(self, text: str):
        if self.stages is not None:
            self.stages.say(text)
        else:
            print(text, file=self.stream, flush=True)


class Stages:
    """Named stages run in order, with "stage i/n" and an overall time left.

    plan: (name, estimated seconds) of the stages that will run, in order
    (a stage may also run without being planned: it is then counted, not
    estimated). `with stages.stage(name):` announces the stage and records
    its seconds in `seconds`; inside, `bar(total)` opens its progress bar and
    `say(msg)` prints a message. stream (default sys.stdout), enabled, every
    and clock as for Progress; plain lines and messages carry the seconds
    since the Stages was made."""

    def __init__(self, plan=(), stream=None, enabled: bool = True, every: float = EVERY, clock=time.monotonic):
        self.stream = sys.stdout if stream is None else stream
        self.enabled = bool(enabled)
        self.every = _every(every)
        self.clock = clock
        self.t0 = clock()
        self.seconds: dict = {}
        self.current: str | None = None
        self._t_stage = self.t0
        self._bar: Progress | None = None
        self.plan(plan)

    def plan(self, plan):
        """(Re)set the stages to come: (name, estimated seconds), in order."""
        planned = {}
        for item in plan:
            try:
                name, cost = item
            except (TypeError, ValueError):
                raise InvalidInput(f"plan: expected (name, seconds) pairs, got {item!r}") from None
            if not isinstance(name, str):
                raise InvalidInput(f"plan: stage names must be strings, got {name!r}")
            planned[name] = float(_amount_arg(f"plan: the estimate of {name!r}", cost))
        self.planned = planned
        self.names = list(self.seconds) + [n for n in planned if n not in self.seconds]  # every stage, in order

    def elapsed(self) -> float:
        return self.clock() - self.t0

    def number(self, name: str) -> str:
        """ "i/n": the stage's place among all stages."""
        return f"{self.names.index(name) + 1}/{len(self.names)}"

    def label(self, desc: str) -> str:
        return desc if self.current is None else f"stage {self.number(self.current)} {desc}"

    def remaining(self, bar: Progress | None = None) -> float:
        """Seconds left of all stages: the current stage's (its open bar's
        estimate, else its plan less its time so far) plus the plans of the
        stages not yet started."""
        later = [s for s in self.planned if s not in self.seconds and s != self.current]
        left = sum(self.planned[s] for s in later)
        if self.current is None:
            return left
        bar = bar if bar is not None else self._bar
        plan_left = max(self.planned.get(self.current, 0.0) - (self.clock() - self._t_stage), 0.0)
        if bar is None or bar.closed or not math.isfinite(measured := bar.remaining()):
            return left + plan_left
        return left + (measured if bar.whole else max(measured, plan_left))

    def say(self, msg: str):
        """A message line, above the bar on a terminal."""
        if not self.enabled:
            return
        text = f"[{self.elapsed():7.1f} s] {msg}"
        if self._bar is not None and self._bar._tqdm is not None and not self._bar.closed:
            self._bar._tqdm.write(text, file=self.stream)
        else:
            print(text, file=self.stream, flush=True)

    def bar(self, total, desc: str | None = None, unit: str = "step", initial=0, whole: bool = True) -> Progress:
        """The progress bar of the current stage (desc: default the stage's
        name). whole=False: the bar covers only part of the stage, so the
        stage's time left is at least what its plan leaves."""
        self._bar = Progress(
            total,
            desc if desc is not None else (self.current or ""),
            unit,
            self.stream,
            self.enabled,
            self.every,
            initial,
            stages=self,
            whole=whole,
            clock=self.clock,
        )
        return self._bar

    def stage(self, name: str):
        """Context manager of one stage: announced, timed into `seconds`."""
        return _Stage(self, name)


class _Stage:
    def __init__(self, stages: Stages, name: str):
        self.stages, self.name = stages, name

    def __enter__(self):
        st = self.stages
        if self.name not in st.names:
            st.names.append(self.name)
        st.current, st._t_stage, st._bar = self.name, st.clock(), None
        est = st.planned.get(self.name)
        note = (
            f" (estimated {format_seconds(est)}; all stages ~{format_seconds(st.remaining())} left)"
            if est is not None
            else ""
        )
        st.say(f"stage {st.number(self.name)}: {self.name} ...{note}")
        return self

    def __exit__(self, exc_type, *exc):
        st = self.stages
        dt = st.clock() - st._t_stage
        st.seconds[self.name] = st.seconds.get(self.name, 0.0) + dt
        if st._bar is not None:
            st._bar.close()
        st.current, st._bar = None, None
        done = f"done in {format_seconds(dt)}" if exc_type is None else f"FAILED after {format_seconds(dt)}"
        st.say(f"stage {st.number(self.name)} {done}: {self.name}")
        return False


def progress_bar(progress, total, desc: str, unit: str = "step", initial=0) -> Progress | None:
    """The bar a long loop should update, from its `progress=` argument:
    False or None: no bar (None); True: a Progress on sys.stderr; a Stages:
    a bar of its current stage, on its stream."""
    if progress is None or progress is False:
        return None
    if progress is True:
        return Progress(total, desc, unit, initial=initial)
    if isinstance(progress, Stages):
        return progress.bar(total, desc, unit, initial)
    raise InvalidInput(
        f"progress: expected True, False, None or a granstab.progress.Stages, got {type(progress).__name__}"
    )
