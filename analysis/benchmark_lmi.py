"""Benchmark of condition (15): common P_psi found and verified, paper scenario.

Target (issue 4): configuration set with 72 samples (n = 2, nu = 7, P is 16 x 16), certificate
found and verified in under 2 s median. Run:

    python analysis/benchmark_lmi.py [--repeat 7]

It times :func:`imdob.robust.robust_analysis` without the scale bisection (set, dense Hurwitz
scan, search, verification on the 4x denser grid), the search alone, and, for information,
the box and ratio sets and the admissible-scale bisection. Prints one JSON object.
"""

from __future__ import annotations

import argparse
import json
import statistics
import time

from imdob.lyapunov_search import common_lyapunov
from imdob.robust import A_psi, robust_analysis
from imdob.robust_scale import admissible_scale
from imdob.scenario import load_scenario
from imdob.uncertainty import configuration_set


def _median(call, repeat: int) -> dict:
    times = []
    result = None
    for _ in range(repeat):
        start = time.perf_counter()
        result = call()
        times.append(time.perf_counter() - start)
    return {"median_s": statistics.median(times), "min_s": min(times), "max_s": max(times)}, result


def bench_lmi(repeat: int = 7) -> dict:
    """Median wall times [s]; ``target_met`` for the 2 s configuration-set target."""
    scenario = load_scenario()
    out: dict = {"repeat": repeat}
    timing, res = _median(
        lambda: robust_analysis(scenario, "configuration", 72, scale=False), repeat
    )
    out["configuration_72_found_and_verified"] = timing | {
        "feasible": res.feasible,
        "verified": res.verification is not None and res.verification.holds,
        "dense_samples": res.dense.n_samples,
        "iterations": res.search.iterations,
    }
    u = configuration_set(scenario, 72)
    A = A_psi(u.M, u.M_bar, scenario.internal_model.alpha, scenario.mu)
    out["configuration_72_search_only"], _ = _median(lambda: common_lyapunov(A), repeat)
    out["configuration_72_decide_only"], _ = _median(
        lambda: common_lyapunov(A, optimise=False), repeat
    )
    for name in ("ratio", "box"):
        timing, res = _median(lambda n=name: robust_analysis(scenario, n, scale=False), 3)
        out[f"{name}_default"] = timing | {"n_samples": res.uncertainty.n_samples}
    timing, scale = _median(lambda: admissible_scale(scenario, "configuration", 72), 1)
    out["configuration_72_admissible_scale"] = timing | {"admissible": scale.admissible}
    out["target_met"] = out["configuration_72_found_and_verified"]["median_s"] < 2.0
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=7)
    print(json.dumps(bench_lmi(parser.parse_args().repeat), indent=1))


if __name__ == "__main__":
    main()
