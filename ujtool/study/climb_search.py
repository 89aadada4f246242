"""The search of `design for-tube`: Optuna's TPE sampler, two objectives under constraints,
trials run on Dask, the study kept in a journal file that a second run resumes.

**Why TPE, not NSGA-II.** A trial is a MuJoCo run of seconds to tens of seconds, so a search
has tens to a few hundred trials. NSGA-II needs generations of a population (50 by default)
before its front means anything; TPE's multi-objective form (MOTPE) models the good and the
bad trials from the first ten, and its constraint handling (c-TPE: the feasible trials are
ranked by their objectives, the infeasible ones by their total violation) learns where the
checks fail. Trials asked while others run see them through the constant liar.

**Repeatable and resumable.** Trials are asked in batches of ``BATCH`` (trial numbers
``b BATCH`` to ``(b + 1) BATCH - 1``), all of a batch before any runs, and a batch is asked
only when the one before has finished; each trial is asked of a sampler seeded from the
search's seed and the trial's number. So a trial's values depend only on the seed and the
trials before its batch, never on which worker finished first, and a search stopped part way
and run again asks exactly what it would have asked: the trials it had asked and not finished
are run with their values, the finished ones are never run again.

The first trials (``base_trials``) hold the base design's own keys (the links, the spools)
and search only the routing and the gait: the base design's best is the comparison the
summary makes, and they start the search from a design that is known to build.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import math
import warnings
from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import OutputError
from ..io.files import strict_json
from .climb_space import Space
from .climb_trial import CHECKS, TrialResult

#: Trials asked together (see the module's docstring).
BATCH = 4
#: Trials of TPE's random start (or a quarter of the search, when that is fewer).
STARTUP = 10
#: The chosen design keeps at least this share of its servos' torque in reserve.
TORQUE_MARGIN = 0.3
STUDY = "for-tube"
JOURNAL = "study.journal"
#: What an infeasible trial that never ran is told, so that TPE can rank it (only its
#: constraints count then); the trial's own row keeps NaN.
PLACEHOLDER = (0.0, 1.0)

Progress = Callable[[int, int, int, float], None]  # done, total, feasible, best speed


@dataclass(frozen=True)
class Done:
    """A finished trial: its number, values and result."""

    number: int
    values: dict[str, Any]
    result: TrialResult
    base: bool  # one of the base design's trials


def _sampler(seed: int, number: int, startup: int) -> Any:
    from optuna.samplers import TPESampler

    state = int(np.random.SeedSequence([seed, number]).generate_state(1)[0])
    return TPESampler(seed=state, n_startup_trials=startup, multivariate=True,
                      constant_liar=True)


@contextlib.contextmanager
def quiet_optuna() -> Iterator[None]:
    """Optuna's INFO log lines and experimental-feature warnings off: the command's own
    progress says what is happening."""
    import optuna

    level = optuna.logging.get_verbosity()
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", category=optuna.exceptions.ExperimentalWarning)
        try:
            yield
        finally:
            optuna.logging.set_verbosity(level)


def fingerprint(request: Mapping[str, Any]) -> str:
    """A hash of what decides the search's trials: another request is not resumed."""
    from .. import __version__

    blob = json.dumps({"version": __version__, **request}, sort_keys=True, default=str)
    return hashlib.sha256(blob.encode()).hexdigest()[:16]


class Search:
    """One search: ``evaluate(values) -> TrialResult`` (run on ``client``'s workers, or in
    this process without one) over ``space``, ``trials`` in all, kept in ``folder``'s
    journal; ``request`` (JSON-able) names what was asked, and a journal of another request
    is refused."""

    def __init__(self, space: Space, evaluate: Callable[[Mapping[str, Any]], TrialResult],
                 folder: Path, *, trials: int, seed: int, request: Mapping[str, Any],
                 base_values: Mapping[str, Any] | None = None, base_trials: int = 0) -> None:
        self.space, self.evaluate, self.folder = space, evaluate, Path(folder)
        self.trials, self.seed = trials, seed
        self.base_values = dict(base_values or {})
        self.base_trials = base_trials if self.base_values else 0
        self.startup = max(2, min(STARTUP, trials // 4))
        self.key = fingerprint({**request, "space": space.to_json(), "seed": seed,
                                "base": self.base_values, "base_trials": self.base_trials})
        self.resumed = 0

    # -- the study ---------------------------------------------------------------------------
    def open(self) -> Any:
        import optuna

        path = self.folder / JOURNAL
        try:
            self.folder.mkdir(parents=True, exist_ok=True)
            study = optuna.create_study(study_name=STUDY, storage=journal(self.folder),
                                        directions=["maximize", "minimize"],
                                        load_if_exists=True)
        except OSError as exc:
            raise OutputError(f"{path}: cannot keep the search's study there ({exc})") from exc
        held = study.user_attrs.get("fingerprint")
        if held is None:
            study.set_user_attr("fingerprint", self.key)
            study.set_user_attr("startup_trials", self.startup)
        elif held != self.key:
            raise OutputError(f"--out {self.folder}: holds a search of another request (base, "
                              "tube, slope, bounds or seed); choose a new folder, or repeat "
                              "that request to resume it")
        # the random start as the search began (a resume asking for more trials keeps it)
        self.startup = int(study.user_attrs.get("startup_trials", self.startup))
        return study

    def run(self, client: Any = None, progress: Progress | None = None) -> list[Done]:
        """Run the trials not finished yet; every finished trial, in order of number."""
        from optuna.trial import TrialState

        with quiet_optuna():
            study = self.open()
            finished = [t for t in study.get_trials(deepcopy=False)
                        if t.state == TrialState.COMPLETE]
            self.resumed = len(finished)
            done = {t.number: self._done(t) for t in finished}
            self._report(done, progress)
            while len(done) < self.trials:
                batch = self._batch(study)
                if not batch:
                    break
                for number, trial, result in self._evaluate(batch, client):
                    self._tell(study, trial, result)
                    done[number] = Done(number, self.space.values(trial.params), result,
                                        number < self.base_trials)
                    self._report(done, progress)
            return [done[k] for k in sorted(done)]

    def _batch(self, study: Any) -> list[Any]:
        """The trials to run next: those asked and not finished (a stopped search's), and
        the rest of their batch; else the next batch."""
        from optuna.trial import Trial, TrialState

        every = study.get_trials(deepcopy=False)
        asked = [Trial(study, t._trial_id) for t in every if t.state == TrialState.RUNNING]
        count = len(every)
        if count % BATCH:  # a batch stopped while it was asked: the rest of it
            end = count - count % BATCH + BATCH
        else:
            end = count if asked else count + BATCH
        for number in range(count, max(count, min(end, self.trials))):
            if number < self.base_trials:
                study.enqueue_trial({k: v for k, v in self.base_values.items()
                                     if k in self.space.keys})
            study.sampler = _sampler(self.seed, number, self.startup)
            asked.append(study.ask(self.space.distributions()))
        return asked

    def _evaluate(self, batch: list[Any], client: Any) -> Iterator[tuple[int, Any, TrialResult]]:
        """Each trial of the batch evaluated, as it finishes."""
        if client is None:
            for trial in batch:
                yield trial.number, trial, self.evaluate(self.space.values(trial.params))
            return
        from dask.distributed import as_completed

        remote = client.scatter(self.evaluate, broadcast=True)
        futures = {client.submit(_call, remote, self.space.values(t.params), pure=False): t
                   for t in batch}
        try:
            for future in as_completed(list(futures)):
                trial = futures[future]
                yield trial.number, trial, future.result()
                future.release()
        except BaseException:  # Ctrl-C, a signal: stop the rest; the journal keeps them
            client.cancel(list(futures))
            raise

    @staticmethod
    def _tell(study: Any, trial: Any, result: TrialResult) -> None:
        for check in CHECKS:  # a check not reached counts as passed: the first failing
            v = result.violations.get(check, 0.0)  # one ranks the trial
            trial.set_constraint(check, max(-1.0, min(1e6, v)) if math.isfinite(v) else 1.0)
        trial.set_user_attr("result", strict_json({"measures": result.measures,
                                                 "violations": result.violations,
                                                 "reason": result.reason,
                                                 "detail": result.detail}))
        speed, torque = result.speed_mm_s, result.torque_fraction
        values = (speed if math.isfinite(speed) else PLACEHOLDER[0],
                  torque if math.isfinite(torque) else PLACEHOLDER[1])
        study.tell(trial, values)

    def _done(self, frozen: Any) -> Done:
        saved = frozen.user_attrs.get("result", {})
        result = TrialResult(dict(saved.get("measures", {})),
                             {k: float(v) for k, v in saved.get("violations", {}).items()},
                             saved.get("reason"), saved.get("detail"))
        return Done(frozen.number, self.space.values(frozen.params), result,
                    frozen.number < self.base_trials)

    def _report(self, done: Mapping[int, Done], progress: Progress | None) -> None:
        if progress is None:
            return
        feasible = [d.result.speed_mm_s for d in done.values() if d.result.feasible]
        progress(len(done), self.trials, len(feasible), max(feasible, default=math.nan))


def journal(folder: Path) -> Any:
    """The search's storage: Optuna's journal file ``folder/study.journal``, locked by a
    lock file (readers and the writer may be separate processes)."""
    from optuna.storages import JournalStorage
    from optuna.storages.journal import JournalFileBackend, JournalFileOpenLock

    path = str(Path(folder) / JOURNAL)
    return JournalStorage(JournalFileBackend(path, lock_obj=JournalFileOpenLock(path)))


def finished_trials(folder: Path) -> int:
    """How many trials the journal in ``folder`` holds finished (0 without one): a search
    that has them all needs no cluster."""
    import optuna
    from optuna.trial import TrialState

    if not (Path(folder) / JOURNAL).is_file():
        return 0
    with quiet_optuna():
        try:
            study = optuna.load_study(study_name=STUDY, storage=journal(folder))
        except (KeyError, ValueError, OSError):  # not a journal of ours: open() will say
            return 0
        return sum(t.state == TrialState.COMPLETE for t in study.get_trials(deepcopy=False))


def _call(evaluate: Callable[[Mapping[str, Any]], TrialResult], values: Mapping[str, Any]
          ) -> TrialResult:
    return evaluate(values)


# -- the result -----------------------------------------------------------------------------

def chosen(done: list[Done], margin: float = TORQUE_MARGIN) -> Done | None:
    """The fastest feasible trial that keeps ``margin`` of its servos' torque in reserve
    (torque fraction at most 1 - margin); of equally fast ones the one with less torque,
    then the first."""
    ok = [d for d in done if d.result.feasible and d.result.torque_fraction <= 1 - margin]
    return max(ok, key=lambda d: (d.result.speed_mm_s, -d.result.torque_fraction, -d.number),
               default=None)


def front(done: list[Done]) -> list[Done]:
    """The feasible trials no other feasible trial beats in both speed (more) and torque
    fraction (less), by speed."""
    from .measures import pareto_front

    ok = [d for d in done if d.result.feasible]
    if not ok:
        return []
    speed = np.array([d.result.speed_mm_s for d in ok])
    torque = np.array([d.result.torque_fraction for d in ok])
    return [ok[k] for k in pareto_front(speed, torque, maximize=(True, False))]


def counts(done: list[Done]) -> dict[str, int]:
    """Trials by reason (``feasible`` for those that pass every check), in the checks'
    order."""
    out: dict[str, int] = {}
    for reason in ("feasible", *CHECKS, "error"):
        n = sum(1 for d in done if (d.result.reason or "feasible") == reason
                and (reason != "feasible" or d.result.feasible))
        if n:
            out[reason] = n
    return out
