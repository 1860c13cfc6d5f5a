"""Project runs (the real node processes, through quartercar_scenario's Runner) with per-node CPU and RSS.

MonitoredRunner wraps Runner: it keeps the Popen of every node it starts, and a sampler thread reads
/proc/<pid>/stat (utime+stime) and /proc/<pid>/status (VmRSS, involuntary switches) every 0.25 s, with
the machine's steal time (/proc/stat: the hypervisor ran something else on our vCPUs) and CPU pressure
(/proc/pressure/cpu). Figures are taken over the plant's run only (between its "started" and "finished"
events), so process start-up (imports, discovery) is excluded. The nodes' scheduling is the Runner's own
(`rt_priority`), as a user's `quartercar simulate` gets it.
"""
from __future__ import annotations

import os
import threading
import time

from quartercar_scenario.runner import RunError, Runner
from quartercar_scenario.scenario import Scenario

CLK_TCK = os.sysconf("SC_CLK_TCK")
SAMPLE_PERIOD_S = 0.25


def proc_cpu_s(pid: int) -> float | None:
    try:
        with open(f"/proc/{pid}/stat") as stream:
            fields = stream.read().rsplit(")", 1)[1].split()
        return (int(fields[11]) + int(fields[12])) / CLK_TCK  # utime, stime (fields 14, 15)
    except (OSError, IndexError, ValueError):
        return None


def proc_status_value(pid: int, key: str) -> int | None:
    """An integer field of /proc/PID/status (its first word), None if the process or the field is gone."""
    try:
        with open(f"/proc/{pid}/status") as stream:
            for line in stream:
                if line.startswith(key + ":"):
                    return int(line.split()[1])
    except OSError:
        return None
    return None


def proc_rss_kb(pid: int) -> int | None:
    return proc_status_value(pid, "VmRSS")


def proc_involuntary_switches(pid: int) -> int | None:
    """Times the kernel took the CPU from the process's main thread."""
    return proc_status_value(pid, "nonvoluntary_ctxt_switches")


def machine_counters() -> tuple[float | None, float | None]:
    """(steal s summed over the CPUs, CPU pressure "some" s): how long the hypervisor kept our vCPUs, and how
    long at least one task waited for a CPU, since boot."""
    steal = pressure = None
    try:
        with open("/proc/stat") as stream:
            steal = int(stream.readline().split()[8]) / CLK_TCK
    except (OSError, IndexError, ValueError):
        pass
    try:
        with open("/proc/pressure/cpu") as stream:
            pressure = int(stream.readline().rsplit("total=", 1)[1]) / 1e6
    except (OSError, IndexError, ValueError):
        pass
    return steal, pressure


class MonitoredRunner(Runner):
    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self.nodes: dict[str, int] = {}
        self.samples: list[tuple[float, dict[str, tuple[float | None, int | None]]]] = []
        self.machine: list[tuple[float, tuple[float | None, float | None]]] = []
        self.window: list[float | None] = [None, None]
        self._stop_sampling = threading.Event()
        self._sampler: threading.Thread | None = None

    def _sample_loop(self) -> None:
        while not self._stop_sampling.is_set():
            now = time.monotonic()
            self.nodes.update({p.spec.name: p.process.pid for p in list(self.current)})  # started meanwhile
            self.samples.append((now, {n: (proc_cpu_s(p), proc_rss_kb(p), proc_involuntary_switches(p))
                                       for n, p in list(self.nodes.items())}))
            self.machine.append((now, machine_counters()))
            events = self.current_run.events.events if self.current_run is not None else []
            if self.window[0] is None and any(e.get("event") == "started" for e in events):
                self.window[0] = now
            if self.window[1] is None and any(e.get("event") in ("finished", "diverged", "road_lost")
                                              for e in events):
                self.window[1] = now
            self._stop_sampling.wait(SAMPLE_PERIOD_S)

    def monitored_run(self, scenario: Scenario, output: str) -> dict:
        self.nodes.clear()
        self.samples.clear()
        self.machine.clear()
        self.window = [None, None]
        self._stop_sampling.clear()
        self._sampler = threading.Thread(target=self._sample_loop, daemon=True)
        self._sampler.start()
        t0 = time.monotonic()
        try:
            result = self.run(scenario, output)
        except RunError as error:  # a failed long run still tells its memory and what the recorder got
            return {"summary": {}, "status": "failed", "error": str(error), "nodes": self.node_usage(),
                    "recorder_counts": dict(self.current_run.status.counts if self.current_run else {}),
                    "total_wall_s": time.monotonic() - t0, "scheduling": self.scheduling}
        finally:
            self._stop_sampling.set()
            self._sampler.join()
        return {"summary": result.plant_summary, "status": result.status,
                "recorder_counts": result.recorder_counts, "nodes": self.node_usage(),
                "total_wall_s": time.monotonic() - t0, "scheduling": self.scheduling,
                "machine": self.machine_usage()}

    def machine_usage(self) -> dict:
        """Steal and CPU pressure over the plant's run: seconds, and % of its wall time."""
        start, end = self.window
        inside = [m for m in self.machine if m[0] >= (start or 0) and (end is None or m[0] <= end)]
        if len(inside) < 2:
            return {}
        (t_a, (steal_a, pressure_a)), (t_b, (steal_b, pressure_b)) = inside[0], inside[-1]
        out = {}
        if steal_a is not None and steal_b is not None:
            out["steal_ms"] = 1e3 * (steal_b - steal_a)
        if pressure_a is not None and pressure_b is not None and t_b > t_a:
            out["cpu_pressure_pct"] = 100.0 * (pressure_b - pressure_a) / (t_b - t_a)
        return out

    def node_usage(self) -> dict:
        start, end = self.window
        inside = [s for s in self.samples if s[0] >= (start or 0) and (end is None or s[0] <= end)]
        if len(inside) < 2:
            inside = self.samples
        out = {}
        if len(inside) < 2:
            return out
        for name in self.nodes:
            cpu = [(t, v[name][0]) for t, v in inside if name in v and v[name][0] is not None]
            (t_a, cpu_a), (t_b, cpu_b) = (cpu[0], cpu[-1]) if len(cpu) >= 2 else ((0, None), (0, None))
            span = t_b - t_a
            switches = [(t, v[name][2]) for t, v in inside if name in v and v[name][2] is not None]
            rss = [s[1][name][1] for s in inside if name in s[1] and s[1][name][1]]
            # RSS growth: the first sample 10 % into the run (after warm-up) vs the last one
            warm = rss[len(rss) // 10] if rss else None
            out[name] = {
                "cpu_pct": None if cpu_a is None or cpu_b is None or span <= 0 else 100.0 * (cpu_b - cpu_a) / span,
                "rss_mb_start": rss[0] / 1024 if rss else None,
                "rss_mb_end": rss[-1] / 1024 if rss else None,
                "rss_mb_max": max(rss) / 1024 if rss else None,
                "rss_growth_pct": 100.0 * (rss[-1] - warm) / warm if warm else None,
                "involuntary_switches_per_s": (switches[-1][1] - switches[0][1]) / (switches[-1][0] - switches[0][0])
                if len(switches) >= 2 and switches[-1][0] > switches[0][0] else None,
            }
        return out


def project_run(mode: str, duration: float, output: str, rt_priority: int | None = None, log=lambda *_: None,
                controller: str = "pid", profile: str = "step", environ: dict | None = None,
                pin_cpus: bool = False, composed: bool = False) -> dict:
    """One run of the scenario through MonitoredRunner. rt_priority: the Runner's (realtime: None is
    SCHED_FIFO where permitted, 0 normal scheduling)."""
    runner = MonitoredRunner(log=log, rt_priority=rt_priority, environ=environ, pin_cpus=pin_cpus, composed=composed)
    try:
        return runner.monitored_run(Scenario(profile=profile, controller=controller, mode=mode,
                                             duration=duration, label=f"bench-{mode}"), output)
    finally:
        runner.close()
