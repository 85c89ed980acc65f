"""Where campaign episodes run: in this process, in local worker processes, or on Ray.

Every backend takes a list of :class:`EpisodeSpec` and calls ``on_row(row)`` in the parent
process once per spec, as each episode finishes (in completion order). Workers only compute;
they never write files, so the parent is the only writer of ``results.csv``.

One episode is a pure function of its spec (scenario, planner, fidelity, seed, options), so
the rows do not depend on the backend or the number of workers; only the timing columns do.

Failure handling:

- an exception inside an episode becomes a row with ``status="error"`` (:func:`run_spec`);
- local processes: a dead worker breaks a :class:`~concurrent.futures.ProcessPoolExecutor`.
  The episodes that were in flight are then re-run one at a time in a fresh single-worker
  pool, so the one that kills its worker is found; it gets ``status="error"`` after
  :data:`ISOLATED_ATTEMPTS` deaths. The rest of the campaign continues in a new pool;
- Ray: tasks are retried on worker loss (``max_retries``); a task that still fails becomes an
  error row.

No process outlives the campaign: local workers get a parent-death signal
(:func:`die_with_parent`); a local Ray started by :class:`RaySession` is shut down by its
``close`` and, should the campaign be SIGKILLed, its remaining processes are stopped by a small
watcher process (:func:`start_reaper`).
"""

from __future__ import annotations

import contextlib
import ctypes
import importlib
import importlib.util
import os
import signal
import socket
import subprocess
import sys
import threading
import time
import traceback
from collections.abc import Callable, Iterator, Mapping, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from aavsim.campaign import timing
from aavsim.config import Scenario
from aavsim.errors import AavsimError, ConfigError
from aavsim.sim.factors import Factors

#: Times an episode may kill its worker when run alone before it is recorded as an error.
ISOLATED_ATTEMPTS = 2
#: Ray retries of a task whose worker died.
RAY_MAX_RETRIES = 3
#: ``prctl`` option: the signal a process gets when its parent thread dies (linux/prctl.h).
PR_SET_PDEATHSIG = 1
#: Seconds between parent checks of the watchdog used where ``prctl`` is not available.
WATCHDOG_PERIOD_S = 1.0
#: Seconds to wait for a Ray cluster address to accept a connection.
RAY_CONNECT_TIMEOUT_S = 10.0

#: ``results.csv`` columns of the ``ray`` sensing factor: victim-steps and vehicle–victim
#: pair-steps the terrain hid (empty with ``paper`` sensing).
SIGHT_COLUMNS = ("hidden_by_terrain", "pairs_hidden_by_terrain")
#: ``results.csv`` columns from ``summary.json["physics"]`` (empty without physics).
PHYSICS_COLUMNS = ("peak_contact_force_N", "peak_accel_mps2", "peak_accel_no_collision_mps2",
                   "peak_accel_window_mps2", "vehicle_contacts", "peak_vehicle_contact_force_N",
                   "physics_warnings")

Row = dict[str, Any]
OnRow = Callable[[Row], None]

#: Key of a row (not a ``results.csv`` column) with the episode's timing (see :func:`run_spec`).
TIMING_KEY = "_timing"
#: Episodes queued per local worker beyond the one it runs, so that a worker finishing one
#: starts the next at once instead of waiting for the parent to record the row and submit.
QUEUED_PER_WORKER = 1
#: Steps of the episodes that load the kernels before local workers are forked (:func:`warm_kernels`).
WARM_STEPS = 2
#: Modules the campaign's summary and plots import, imported in a background thread of the
#: parent once the workers run (:func:`start_preload`): at the end a core would idle meanwhile.
SUMMARY_MODULES = ("matplotlib.figure", "matplotlib.backends.backend_agg", "aavsim.output.plots")
#: Set in a local worker by :func:`_init_worker`; sent along with the worker's first row.
_WORKER_INIT: dict[str, float] = {}


@dataclass(frozen=True)
class EpisodeSpec:
    """One episode of a campaign, everything a worker needs (picklable).

    Attributes:
        key: the row key (sweep values as written in the CSV, scenario, planner, fidelity,
            vehicles, victims, sensing, seed).
        sweep: dotted field -> value applied on top of the scenario (already in ``scenario``).
        scenario_label: the scenario as the user named it (``"I"`` or a TOML path).
        scenario: the validated scenario with the sweep applied.
        planner: registered planner name.
        fidelity: the preset's name of ``factors`` or ``"custom"``.
        seed: the episode seed.
        max_steps: episode limit override (``None``: the scenario's).
        planner_options: keyword options of the planner's config.
        plugins: Python files or modules to import before running (they register planners).
        factors: the true world's factors (default: the preset ``fidelity``).
    """

    key: tuple[str, ...]
    sweep: tuple[tuple[str, Any], ...]
    scenario_label: str
    scenario: Scenario
    planner: str
    fidelity: str
    seed: int
    max_steps: int | None = None
    planner_options: Mapping[str, Any] = field(default_factory=dict)
    plugins: tuple[str, ...] = ()
    factors: Factors | None = None

    @property
    def world(self) -> Factors:
        """The true world's factors."""
        from aavsim.sim.factors import PRESETS

        return self.factors if self.factors is not None else PRESETS[self.fidelity]


def load_plugins(plugins: Sequence[str]) -> None:
    """Import plugin modules (``pkg.mod``) or files (``path/to/file.py``) once per process.

    Raises:
        ConfigError: a file that does not exist or a module that cannot be imported.
    """
    for plugin in plugins:
        if plugin.endswith(".py"):
            path = Path(plugin).resolve()
            # A stable name (not hash(): it differs between processes) so each loads once.
            name = "aavsim_plugin_" + "".join(c if c.isalnum() else "_" for c in str(path))
            if name in sys.modules:
                continue
            if not path.is_file():
                raise ConfigError("--plugin", plugin, "no such file")
            spec = importlib.util.spec_from_file_location(name, path)
            if spec is None or spec.loader is None:  # pragma: no cover - a .py file always has one
                raise ConfigError("--plugin", plugin, "cannot be imported")
            module = importlib.util.module_from_spec(spec)
            sys.modules[name] = module
            try:
                spec.loader.exec_module(module)
            except BaseException:
                del sys.modules[name]
                raise
        else:
            try:
                importlib.import_module(plugin)
            except ModuleNotFoundError as exc:
                raise ConfigError("--plugin", plugin, f"no such module ({exc})") from None


def base_row(spec: EpisodeSpec) -> Row:
    """The identifying columns of a spec's row."""
    row: Row = {f: v for f, v in spec.sweep}
    row.update(scenario=spec.scenario_label, planner=spec.planner, fidelity=spec.fidelity,
               **spec.world.as_dict(), seed=spec.seed)
    return row


def error_row(spec: EpisodeSpec, reason: str, wall_s: float = 0.0) -> Row:
    """The row of an episode that did not produce a result."""
    row = base_row(spec)
    row.update(avg_rescue_time=None, rescued=None, n_targets=spec.scenario.n_targets, steps=None,
               planner_ms_median=None, wall_s=round(wall_s, 3), status="error", reason=reason)
    return row


def run_spec(spec: EpisodeSpec) -> Row:
    """Run one episode and return its row; any exception becomes an error row (never raises).

    The row also carries :data:`TIMING_KEY` (not a ``results.csv`` column): this process's pid,
    the episode's start and end (epoch seconds) and its CPU time (``time.process_time``), and,
    in the first row of a local worker, how long the worker's start-up took
    (:func:`_init_worker`). The campaign's timing record is made of them.
    """
    start, cpu0 = time.time(), time.process_time()
    row = _run_episode_row(spec)
    stamp: dict[str, Any] = {"pid": os.getpid(), "start": start, "end": time.time(),
                             "cpu_s": time.process_time() - cpu0}
    if _WORKER_INIT:
        stamp["init"] = dict(_WORKER_INIT)
        _WORKER_INIT.clear()
    row[TIMING_KEY] = stamp
    return row


def _run_episode_row(spec: EpisodeSpec) -> Row:
    from aavsim.sim.episode import run_episode

    t0 = time.perf_counter()
    try:
        load_plugins(spec.plugins)
        result = run_episode(spec.scenario, spec.planner, spec.world, spec.seed,
                             planner_options=dict(spec.planner_options), max_steps=spec.max_steps)
        s = result.summary()
    except Exception as exc:  # the campaign records every failure and goes on
        last = traceback.extract_tb(exc.__traceback__)[-1:]
        where = f" (at {Path(last[0].filename).name}:{last[0].lineno})" if last else ""
        return error_row(spec, f"{type(exc).__name__}: {exc}{where}", time.perf_counter() - t0)
    row = base_row(spec)
    row.update(avg_rescue_time=s["avg_rescue_time"], rescued=s["rescued"], n_targets=s["n_targets"],
               steps=s["steps"], planner_ms_median=s["planner_ms"]["median"], wall_s=s["wall_s"],
               status=s["status"], reason=s["reason"], **physics_columns(s.get("physics")),
               **{c: s.get(c) for c in SIGHT_COLUMNS})
    return row


def physics_columns(physics: Mapping[str, Any] | None) -> Row:
    """The physics diagnostics' ``results.csv`` columns (``None`` each without physics)."""
    if physics is None:
        return dict.fromkeys(PHYSICS_COLUMNS)
    warnings = physics.get("warnings")
    return {**{c: physics.get(c) for c in PHYSICS_COLUMNS[:-1]},
            "physics_warnings": "; ".join(map(str, warnings)) if isinstance(warnings, (list, tuple))
            else warnings}


def run_serial(specs: Sequence[EpisodeSpec], on_row: OnRow) -> None:
    """Run every spec in this process (``--workers 1``)."""
    for spec in specs:
        on_row(run_spec(spec))


def _init_worker(plugins: tuple[str, ...], parent_pid: int) -> None:
    start, cpu0 = time.time(), time.process_time()
    # Ctrl-C goes to the whole process group: only the parent handles it.
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    # A forked worker inherits the campaign's SIGTERM handler, which raises an interrupt: the pool
    # would catch it as the task's result, the worker would live on (ignoring the next TERM) and
    # the campaign's exit would wait for it. The pool stops its workers with SIGTERM: die of it.
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    die_with_parent(parent_pid)
    load_plugins(plugins)
    _WORKER_INIT.update(start=start, end=time.time(), cpu_s=time.process_time() - cpu0)


def die_with_parent(parent_pid: int) -> None:
    """Make this (worker) process die when ``parent_pid`` does, however the parent dies.

    Linux: ``prctl(PR_SET_PDEATHSIG, SIGKILL)``; elsewhere a daemon thread polls the parent
    every :data:`WATCHDOG_PERIOD_S`. A parent already gone ends this process at once.
    """
    if sys.platform.startswith("linux"):
        try:
            libc = ctypes.CDLL(None, use_errno=True)
            if libc.prctl(PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0) == 0:
                if os.getppid() != parent_pid:  # the parent died before the prctl
                    os._exit(1)
                return
        except (OSError, AttributeError):  # pragma: no cover - a libc without prctl
            pass

    def watch() -> None:  # pragma: no cover - used where prctl is not available
        while True:
            if os.getppid() != parent_pid:
                os._exit(1)
            time.sleep(WATCHDOG_PERIOD_S)

    threading.Thread(target=watch, name="aavsim-parent-watchdog", daemon=True).start()


def warm_kernels(specs: Sequence[EpisodeSpec]) -> None:
    """Load the compiled kernels the specs' episodes use into this process, so that local workers
    forked after it inherit them instead of each loading them on its first episode.

    Runs :data:`WARM_STEPS` steps of a few episodes: the first spec of each planner, scenario
    and world not yet covered, of built-in planners only (a plugin's planner could take this
    process down; its kernels load in the workers). Rows do not depend on it: every episode
    draws from its own seed's generators. Exceptions are ignored (the episode reports them).
    """
    from aavsim.sim.episode import run_episode

    for spec in warm_cover(specs):
        with contextlib.suppress(Exception):
            run_episode(spec.scenario, spec.planner, spec.world, spec.seed,
                        planner_options=dict(spec.planner_options), max_steps=WARM_STEPS)


def warm_cover(specs: Sequence[EpisodeSpec]) -> list[EpisodeSpec]:
    """The specs :func:`warm_kernels` runs: the first of each built-in planner, scenario and
    world not yet covered."""
    from planners.base import is_builtin

    covered: set[tuple[str, Any]] = set()
    cover = []
    for spec in specs:
        parts = {("planner", spec.planner), ("scenario", spec.scenario_label), ("world", spec.world)}
        if parts <= covered or not is_builtin(spec.planner):
            continue
        covered |= parts
        cover.append(spec)
    return cover


_PRELOAD: list[threading.Thread] = []


def start_preload(modules: Sequence[str] = SUMMARY_MODULES) -> None:
    """Import ``modules`` in a background thread (once per process; errors are left to the
    import that needs the module). :class:`_Pool` waits for it before forking: a fork while
    another thread is importing could leave a module half-imported in the child."""
    if _PRELOAD:
        return

    def load() -> None:
        for name in modules:
            with contextlib.suppress(Exception):
                importlib.import_module(name)

    thread = threading.Thread(target=load, name="aavsim-preload", daemon=True)
    _PRELOAD.append(thread)
    thread.start()


def _join_preload() -> None:
    for thread in _PRELOAD:
        thread.join()


class _Pool:
    """A process pool; :func:`run_local` keeps ``workers × (1 + QUEUED_PER_WORKER)`` episodes in
    flight (a worker always has the next one queued, and a crash has few suspects)."""

    def __init__(self, workers: int, plugins: tuple[str, ...]) -> None:
        _join_preload()
        self.workers = workers
        self.executor = ProcessPoolExecutor(workers, initializer=_init_worker,
                                            initargs=(plugins, os.getpid()))
        self.in_flight: dict[Future[Row], EpisodeSpec] = {}

    def submit(self, spec: EpisodeSpec) -> None:
        """Queue ``spec``; on a pool a dead worker broke since the last completion, the spec is
        recorded as lost at once (``completed`` yields it with ``None``, and the caller rebuilds
        the pool), instead of the executor's ``BrokenProcessPool`` escaping the campaign."""
        try:
            fut = self.executor.submit(run_spec, spec)
        except BrokenProcessPool as exc:
            fut = Future()
            fut.set_exception(exc)
        self.in_flight[fut] = spec

    def completed(self) -> Iterator[tuple[EpisodeSpec, Row | None]]:
        """Yield finished specs with their row, or ``None`` for each one lost to a broken pool."""
        done, _ = wait(list(self.in_flight), return_when=FIRST_COMPLETED)
        for fut in done:
            spec = self.in_flight.pop(fut)
            try:
                yield spec, fut.result()
            except BrokenProcessPool:
                yield spec, None

    def close(self, *, kill: bool = False) -> None:
        if kill:
            # No public API stops running tasks: terminate the processes this pool started.
            for proc in list((getattr(self.executor, "_processes", None) or {}).values()):
                proc.terminate()
        self.executor.shutdown(wait=not kill, cancel_futures=True)


def run_local(specs: Sequence[EpisodeSpec], workers: int, on_row: OnRow,
              plugins: tuple[str, ...] = ()) -> None:
    """Run specs on ``workers`` local processes, surviving dead workers (see module docstring)."""
    queue = list(reversed(specs))  # pop() from the end keeps the given order
    warm_kernels(specs)
    timing.RECORD.mark("warmed")
    pool = _Pool(workers, plugins)
    depth = workers * (1 + QUEUED_PER_WORKER)
    try:
        while queue or pool.in_flight:
            while queue and len(pool.in_flight) < depth:
                pool.submit(queue.pop())
            start_preload()  # the workers are forked by the first submit
            lost: list[EpisodeSpec] = []
            for spec, row in pool.completed():
                if row is None:
                    lost.append(spec)
                else:
                    on_row(row)
            if lost:
                lost.extend(pool.in_flight.values())
                pool.close(kill=True)
                for spec in lost:
                    on_row(_run_isolated(spec, plugins))
                pool = _Pool(workers, plugins)
    except BaseException:
        pool.close(kill=True)
        raise
    pool.close()


def _run_isolated(spec: EpisodeSpec, plugins: tuple[str, ...]) -> Row:
    """Run one spec alone in fresh single-worker pools until it finishes or kills them all."""
    t0 = time.perf_counter()
    for _ in range(ISOLATED_ATTEMPTS):
        pool = _Pool(1, plugins)
        pool.submit(spec)
        rows = [row for _spec, row in pool.completed()]
        pool.close(kill=rows[0] is None)
        if rows[0] is not None:
            return rows[0]
    return error_row(spec, f"worker process died {ISOLATED_ATTEMPTS} times running this episode",
                     time.perf_counter() - t0)


def _ray_task(spec: EpisodeSpec, warm: list[EpisodeSpec]) -> Row:
    """A Ray task: on a worker's first one, load the kernels of the campaign's episodes
    (:func:`warm_kernels` of ``warm``, timed as that worker's start-up), then run ``spec``."""
    if not _RAY_WARMED:
        _RAY_WARMED.append(True)
        start, cpu0 = time.time(), time.process_time()
        with contextlib.suppress(Exception):  # a bad plugin is the episode's error row
            load_plugins(spec.plugins)
        warm_kernels(warm)
        _WORKER_INIT.update(start=start, end=time.time(), cpu_s=time.process_time() - cpu0)
    return run_spec(spec)


#: Not empty once this (Ray worker) process has run :func:`warm_kernels`.
_RAY_WARMED: list[bool] = []


def require_ray() -> None:
    """Import Ray (slow: only when ``--backend ray`` is asked for).

    Raises:
        AavsimError: Ray is not installed (the ``ray`` extra).
    """
    try:
        import ray  # noqa: F401
    except ImportError:
        raise AavsimError("--backend ray needs the optional 'ray' extra: "
                          "pip install 'aavsim[ray]'") from None


def _check_ray_address(address: str) -> None:
    """Refuse an address that is malformed or where nothing accepts a connection.

    ``ray.init`` retries an unreachable address for minutes; a TCP connection with a timeout of
    :data:`RAY_CONNECT_TIMEOUT_S` answers in seconds. ``auto`` is left to Ray (it reads the
    address of a cluster started on this machine and fails at once without one).

    Raises:
        ConfigError: ``--ray-address``: not ``auto``/``HOST:PORT``/``ray://HOST:PORT``, or no
            answer.
    """
    if address == "auto":
        return
    hostport = address.removeprefix("ray://")
    host, sep, port = hostport.rpartition(":")
    if not sep or not host or not port.isdigit() or not 0 < int(port) < 65536:
        raise ConfigError("--ray-address", address, "expected auto, HOST:PORT or ray://HOST:PORT")
    try:
        with socket.create_connection((host.strip("[]"), int(port)), timeout=RAY_CONNECT_TIMEOUT_S):
            pass
    except OSError as exc:
        why = "timed out" if isinstance(exc, TimeoutError) else (exc.strerror or str(exc))
        raise ConfigError("--ray-address", address,
                          f"no Ray cluster answers there ({why}); start one with `ray start "
                          "--head` or leave out --ray-address for a local Ray") from None


#: A watcher of the local Ray's processes: reads "pid start-time" lines, then waits for the end
#: of its stdin (the campaign closed it, or died however it died) and stops those still running.
#: Ray ties its GCS and raylet to the process that started them, but its node agents outlive a
#: SIGKILL of that process.
_REAPER = r"""
import os, signal, sys, time
def start_time(pid):
    try:
        text = open(f"/proc/{pid}/stat").read()
    except OSError:
        return None
    return text[text.rindex(")") + 2:].split()[19]
pids = {}
for line in sys.stdin:
    if line.strip() == "watch":
        break
    pid, started = line.split()
    pids[int(pid)] = started
sys.stdin.read()
for sig in (signal.SIGTERM, signal.SIGKILL):
    alive = [p for p, started in pids.items() if start_time(p) == started]
    for p in alive:
        try:
            os.kill(p, sig)
        except OSError:
            pass
    if not alive:
        break
    time.sleep(1.0)
"""


def _proc_stat(pid: int) -> tuple[int, str] | None:
    """(parent pid, start time in clock ticks) of a process from ``/proc``, or ``None``."""
    try:
        text = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return None
    fields = text[text.rindex(")") + 2:].split()
    return int(fields[1]), fields[19]


def _descendants(root: int) -> dict[int, str]:
    """Every process below ``root`` (Linux ``/proc``), pid -> start time."""
    stats = {int(e.name): st for e in Path("/proc").iterdir()
             if e.name.isdigit() and (st := _proc_stat(int(e.name))) is not None}
    found: dict[int, str] = {}
    todo = [root]
    while todo:
        parent = todo.pop()
        for pid, (ppid, started) in stats.items():
            if ppid == parent and pid not in found:
                found[pid] = started
                todo.append(pid)
    return found


def start_reaper(pids: Mapping[int, str]) -> subprocess.Popen[bytes] | None:
    """Watch ``pids`` from a separate process that stops them once this process ends.

    Returns:
        The watcher (close its stdin to let it check and exit), or ``None`` without ``/proc``.
    """
    if not pids or not Path("/proc/self/stat").exists():
        return None
    proc = subprocess.Popen([sys.executable, "-c", _REAPER], stdin=subprocess.PIPE,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
    assert proc.stdin is not None
    proc.stdin.write("".join(f"{p} {t}\n" for p, t in pids.items()).encode() + b"watch\n")
    proc.stdin.flush()
    return proc


class RaySession:
    """Ray for one campaign: joined or started before ``--out`` is touched, shut down after.

    A local Ray this session starts is shut down by :meth:`close` (call it from ``finally``; the
    campaign turns SIGTERM into an exception so that it runs then too). A Ray already
    initialised in this process is used as it is and left running.

    Args:
        workers: CPUs of the local Ray started when ``address`` is ``None``.
        address: ``None`` starts a local Ray; ``"auto"`` or ``"HOST:PORT"`` joins a cluster.

    Raises:
        AavsimError: Ray is not installed (the ``ray`` extra).
        ConfigError: the address is malformed, unreachable, or Ray refuses it.
    """

    def __init__(self, workers: int, address: str | None) -> None:
        require_ray()
        import ray

        self.started = False
        self._reaper: subprocess.Popen[bytes] | None = None
        if ray.is_initialized():
            return
        if address is not None:
            _check_ray_address(address)
        in_main = threading.current_thread() is threading.main_thread()
        sigterm = signal.getsignal(signal.SIGTERM) if in_main else None
        try:
            if address is None:
                ray.init(num_cpus=workers, include_dashboard=False, log_to_driver=False)
            else:
                ray.init(address=address, log_to_driver=False)
        except (ConnectionError, RuntimeError, ValueError) as exc:
            first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
            raise ConfigError("--ray-address" if address else "--backend ray", address or "ray",
                              f"Ray did not start ({first})") from None
        finally:
            if in_main and sigterm is not None:
                signal.signal(signal.SIGTERM, sigterm)  # ray.init installs its own; keep the caller's
        self.started = True
        # Started here: whatever this process ends by, nothing of this Ray outlives it.
        self._reaper = start_reaper(_descendants(os.getpid())) if address is None else None

    def close(self) -> None:
        """Shut down the Ray this session started (its raylet, GCS, agents and workers)."""
        if self.started:
            import ray

            ray.shutdown()
            self.started = False
        if self._reaper is not None and self._reaper.stdin is not None:
            self._reaper.stdin.close()
            with contextlib.suppress(subprocess.TimeoutExpired):
                self._reaper.wait(timeout=10)
            self._reaper = None


def run_ray(specs: Sequence[EpisodeSpec], workers: int, on_row: OnRow, address: str | None,
            plugins: tuple[str, ...] = ()) -> None:
    """Run specs as Ray tasks (one CPU each), retried on worker loss.

    Args:
        specs: the episodes.
        workers: CPUs of the local Ray started when none is running in this process.
        on_row: called in this process with each finished row.
        address: used only when no Ray runs in this process yet (see :class:`RaySession`).
        plugins: imported inside each task before it runs.

    Raises:
        AavsimError: Ray is not installed (the ``ray`` extra).
        ConfigError: the address is unreachable.
    """
    session = RaySession(workers, address)
    try:
        run_ray_tasks(specs, on_row, cancel=not session.started)
    finally:
        session.close()


def run_ray_tasks(specs: Sequence[EpisodeSpec], on_row: OnRow, *, cancel: bool = True) -> None:
    """Run specs as tasks of the Ray initialised in this process (see :class:`RaySession`).

    When this is interrupted (Ctrl-C, the campaign's SIGTERM) with ``cancel``, the unfinished
    tasks are cancelled (not forced: a running episode gets ``KeyboardInterrupt``), so that a
    joined cluster does not go on running them. A local Ray the campaign started is not
    cancelled into (``cancel=False``): its shutdown stops every worker. Force-cancelling
    there raced with tasks finishing: Ray's core worker (2.x) then failed a check ("Tried to
    complete task that was not pending") and ended the campaign with exit code 1 instead of
    143, 1 in 6 SIGTERMs on this 2-core machine.
    """
    import ray
    from ray.exceptions import RayError

    task = ray.remote(num_cpus=1, max_retries=RAY_MAX_RETRIES)(_ray_task)
    warm = ray.put(warm_cover(specs))
    refs: dict[Any, EpisodeSpec] = {task.remote(spec, warm): spec for spec in specs}
    start_preload()
    try:
        while refs:
            ready, _ = ray.wait(list(refs), num_returns=1)
            for ref in ready:
                spec = refs.pop(ref)
                try:
                    row = ray.get(ref)
                except RayError as exc:
                    row = error_row(spec, f"ray: {type(exc).__name__}: "
                                          f"{str(exc).splitlines()[0] if str(exc) else ''}")
                on_row(row)
    except BaseException:
        if cancel:
            for ref in refs:
                ray.cancel(ref, force=False)
        raise
