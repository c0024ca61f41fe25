"""The exported C99 step against the Python step the sampled-data simulation runs.

Each 10 s run (the paper arm, the 3-link URDF arm) is replayed through the Python step to
record, per sample, its state before the step, its inputs and its outputs; a small C driver
sets the C state to the recorded one, calls ``imdob_controller_step`` once and prints its
outputs and next state. Sample by sample (not one open-loop replay: ``C(s)`` integrates, and
its gain of ``1 / (sigma^nu D(s))`` would grow any rounding difference without bound when no
loop is closed around it), so each comparison is one step's rounding.
"""

from __future__ import annotations

import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest
from export_cases import chain_replay, replay

from imdob.export.c_code import c_sources
from imdob.export.design import export_controller
from imdob.scenario.digital import DigitalSettings
from imdob.scenario.model import load_scenario, robot_scenario

CC = shutil.which("cc") or shutil.which("gcc")
pytestmark = pytest.mark.skipif(CC is None, reason="no C compiler (cc or gcc) on PATH")
FLAGS = ["-std=c99", "-Wall", "-Wextra", "-Werror", "-O2"]
EPS = np.finfo(float).eps
#: Each compared number is a sum of at most 2 n + nu <= 13 rounded products in either code
#: (error <= 13 eps times the sum of the terms' magnitudes), and Jacobi's and LAPACK's
#: eigenvectors give the same Phi to a few n eps (a matrix function of a symmetric matrix is
#: as well conditioned as the function): at most about 50 eps of the terms' magnitudes, 100
#: with a margin of two (measured: 2.1 eps at most, the paper arm saturated).
ROUNDING = 100 * EPS

DRIVER = r"""
#include <stdio.h>
#include "imdob_controller.h"
int main(void) {
    imdob_state s; imdob_inputs in; imdob_outputs out; int started, i, j;
    imdob_controller_init(&s);
    while (scanf("%d", &started) == 1) {
        s.started = started;
        for (i = 0; i < IMDOB_N; ++i) if (scanf("%lf", &s.u_held[i]) != 1) return 1;
        STATE_IN
        double *fields[] = {in.q, in.dq, in.qd, in.dqd, in.ddqd};
        for (j = 0; j < 5; ++j)
            for (i = 0; i < IMDOB_N; ++i) if (scanf("%lf", &fields[j][i]) != 1) return 1;
        for (i = 0; i < IMDOB_N * IMDOB_N; ++i) if (scanf("%lf", &in.M_bar[i]) != 1) return 1;
        for (i = 0; i < IMDOB_N; ++i) if (scanf("%lf", &in.N_bar[i]) != 1) return 1;
        imdob_controller_step(&s, &in, &out);
        for (i = 0; i < IMDOB_N; ++i) printf("%.17g ", out.tau[i]);
        for (i = 0; i < IMDOB_N; ++i) printf("%.17g ", out.u[i]);
        for (i = 0; i < IMDOB_N; ++i) printf("%.17g ", out.u_apply[i]);
        STATE_OUT
        printf("\n");
    }
    return 0;
}
"""
#: The state each kind of step reads (after ``started``, ``u_held``) and prints, in C.
STATES = {
    "internal_model": (
        """for (i = 0; i < IMDOB_N; ++i) if (scanf("%lf", &s.xi[i]) != 1) return 1;
        for (i = 0; i < IMDOB_N; ++i)
            for (j = 0; j < IMDOB_NU; ++j) if (scanf("%lf", &s.eta[i][j]) != 1) return 1;""",
        """for (i = 0; i < IMDOB_N; ++i) printf("%.17g ", s.xi[i]);
        for (i = 0; i < IMDOB_N; ++i)
            for (j = 0; j < IMDOB_NU; ++j) printf("%.17g ", s.eta[i][j]);""",
    ),
    "acceleration": (
        """for (i = 0; i < IMDOB_N; ++i)
            for (j = 0; j < IMDOB_NU; ++j) if (scanf("%lf", &s.x[i][j]) != 1) return 1;""",
        """for (i = 0; i < IMDOB_N; ++i)
            for (j = 0; j < IMDOB_NU; ++j) printf("%.17g ", s.x[i][j]);""",
    ),
}


def compile_driver(export, folder: Path) -> Path:
    """The export's C files and the driver, compiled with the strict flags."""
    for name, text in c_sources(export).items():
        (folder / name).write_text(text)
    state_in, state_out = STATES[export.kind.name]
    (folder / "driver.c").write_text(
        DRIVER.replace("STATE_IN", state_in).replace("STATE_OUT", state_out)
    )
    program = folder / "driver"
    sources = [str(folder / "imdob_controller.c"), str(folder / "driver.c")]
    subprocess.run([CC, *FLAGS, "-I", str(folder), *sources, "-o", str(program), "-lm"], check=True)
    return program


def run_driver(program: Path, rows: np.ndarray) -> np.ndarray:
    """The driver's outputs, one line per row ``(started, u_held, state, inputs)``."""
    lines = [f"{int(r[0])} " + " ".join(repr(float(x)) for x in r[1:]) for r in rows]
    done = subprocess.run(
        [str(program)], input="\n".join(lines) + "\n", capture_output=True, text=True, check=True
    )
    return np.array([line.split() for line in done.stdout.splitlines()], dtype=float)


CASES = {
    "paper, zoh, delay 1, saturated": (
        lambda: load_scenario().replace_observer("proposed", sigma=0.3),
        DigitalSettings(delay=1, torque_limits=(30.0, 9.0)),
    ),
    "paper, tustin": (
        lambda: load_scenario().replace_observer("proposed", sigma=0.3),
        DigitalSettings(method="tustin"),
    ),
    "3-link URDF, zoh": (
        lambda: robot_scenario(
            str(Path(__file__).parents[1] / "data" / "three_link_planar.urdf")
        ).replace_observer("proposed", sigma=0.5, mu=2.0),
        DigitalSettings(),
    ),
}


@pytest.mark.parametrize("case", list(CASES))
def test_c_step_equals_the_python_step_at_every_sample(case, tmp_path):
    make, settings = CASES[case]
    if case.startswith("3-link"):
        pytest.importorskip("pinocchio")
    rec = replay(make(), settings)
    K, n = rec.tau.shape
    nu = rec.export.nu
    state = np.hstack([rec.xi, rec.eta.reshape(K, -1)])
    rows = np.hstack([rec.started[:, None], rec.u_held, state, rec.inputs])
    out = run_driver(compile_driver(rec.export, tmp_path), rows)
    assert out.shape == (K, 3 * n + n + n * nu)
    tau, u, u_apply = out[:, :n], out[:, n : 2 * n], out[:, 2 * n : 3 * n]
    xi, eta = out[:, 3 * n : 4 * n], out[:, 4 * n :].reshape(K, n, nu)
    p = rec.export.parameters
    M = np.abs(rec.inputs[:, 5 * n : 5 * n + n * n].reshape(K, n, n))
    rate = np.array(p["gains"]) / p["sigma"]
    r_scale = np.einsum("kij,kj->ki", M, np.abs(rec.v)) + rate * np.abs(rec.x)
    C, D = np.abs(np.array(p["C"])), np.abs(np.array(p["D"]))
    tau_scale = np.einsum("ij,kij->ki", C, np.abs(rec.eta)) + D * r_scale
    assert np.all(np.abs(tau - rec.tau) <= ROUNDING * tau_scale)
    # the clip: identical where the torque is not at a limit within rounding
    assert np.all(np.abs(u - rec.u) <= ROUNDING * tau_scale)
    # the delay and the hold against the simulation's own applied torque
    held_scale = np.vstack([np.zeros(n), tau_scale[:-1]]) if rec.export.delay else tau_scale
    assert np.all(np.abs(u_apply - rec.run.u.T) <= ROUNDING * held_scale)
    xi_scale = np.abs(rec.inputs[:, n : 2 * n]) + n * np.max(np.abs(rec.x), axis=1)[:, None]
    assert np.all(np.abs(xi - rec.xi_next) <= ROUNDING * xi_scale)
    A, B = np.abs(np.array(p["A"])), np.abs(np.array(p["B"]))
    w_scale = r_scale + (np.abs(rec.u) + np.abs(rec.tau)) / D
    eta_scale = np.einsum("ijl,kil->kij", A, np.abs(rec.eta)) + B * w_scale[:, :, None]
    assert np.all(np.abs(eta - rec.eta_next) <= ROUNDING * eta_scale)
    if settings.torque_limits is not None:  # the case exercises the saturation
        assert np.mean(rec.u != rec.tau) > 0.01


def test_the_c_sources_include_only_math_and_string_and_allocate_nothing():
    export = export_controller(load_scenario())
    source = c_sources(export)["imdob_controller.c"]
    includes = {line.split()[1] for line in source.splitlines() if line.startswith("#include")}
    assert includes == {"<math.h>", "<string.h>", '"imdob_controller.h"'}
    assert not any(word in source for word in ("malloc", "calloc", "realloc", "free("))


def test_the_readme_host_loop_compiles(tmp_path):
    """The README's ten-line host loop, with the host's functions declared, against the
    paper controller's exported header."""
    readme = (Path(__file__).parents[2] / "README.md").read_text()
    section = readme.split("## Export", 1)[1]
    loop = section.split("```c\n", 1)[1].split("```", 1)[0]
    assert 8 <= len(loop.strip().splitlines()) <= 12
    for name, text in c_sources(export_controller(load_scenario())).items():
        (tmp_path / name).write_text(text)
    host = (
        '#include "imdob_controller.h"\n'
        "void read_sensors(double *q, double *dq);\n"
        "void reference(double *qd, double *dqd, double *ddqd);\n"
        "void host_inertia(const double *q, double *M_bar);\n"
        "void host_bias(const double *q, const double *dq, double *N_bar);\n"
        "void apply_torque(const double *u);\n"
        "void host_loop(void) {\n" + loop + "}\n"
    )
    (tmp_path / "host.c").write_text(host)
    subprocess.run(
        [
            CC,
            *FLAGS,
            "-c",
            "-I",
            str(tmp_path),
            str(tmp_path / "host.c"),
            "-o",
            str(tmp_path / "host.o"),
        ],
        check=True,
    )


@pytest.mark.parametrize("observer", ["dob", "eso"])
@pytest.mark.parametrize(
    "settings",
    [DigitalSettings(), DigitalSettings(method="tustin", delay=1, torque_limits=(30.0, 9.0))],
    ids=["zoh", "tustin-saturated-delay"],
)
def test_c_chain_step_equals_the_python_step_at_every_sample(observer, settings, tmp_path):
    """The acceleration observers' C step (Cholesky for M-bar^-1) against the Python step,
    sample by sample on 10 s of the paper arm; the tolerance as above, with the solve's error
    bound cond(M-bar) eps |M-bar^-1| |u - N-bar| for b."""
    rec = chain_replay(load_scenario(), settings, observer)
    assert np.array_equal(rec.tau, rec.run.tau.T)  # the simulation ran this step (from YAML)
    K, n = rec.tau.shape
    k = rec.export.nu
    rows = np.hstack([rec.started[:, None], rec.u_held, rec.x.reshape(K, -1), rec.inputs])
    out = run_driver(compile_driver(rec.export, tmp_path), rows)
    assert out.shape == (K, 3 * n + n * k)
    p = rec.export.parameters
    M = rec.inputs[:, 5 * n : 5 * n + n * n].reshape(K, n, n)
    N, dq = rec.inputs[:, -n:], rec.inputs[:, n : 2 * n]
    C, d_rate, d_acc = np.abs(np.array(p["C"])), np.abs(np.array(p["D_rate"])), np.array(p["D_acc"])
    f_scale = np.einsum("ij,kij->ki", C, np.abs(rec.x)) + d_rate * np.abs(dq)
    tau_scale = (
        np.einsum("kij,kj->ki", np.abs(M), np.abs(rec.v) + f_scale)
        + (1 + np.abs(d_acc)) * np.abs(N)
    ) / np.abs(1 + d_acc)
    tau, u, u_apply = out[:, :n], out[:, n : 2 * n], out[:, 2 * n : 3 * n]
    assert np.all(np.abs(tau - rec.tau) <= ROUNDING * tau_scale)
    assert np.all(np.abs(u - rec.u) <= ROUNDING * tau_scale)
    held_scale = np.vstack([np.zeros(n), tau_scale[:-1]]) if rec.export.delay else tau_scale
    assert np.all(np.abs(u_apply - rec.run.u.T) <= ROUNDING * held_scale)
    M_inv = np.linalg.inv(M)
    b = np.einsum("kij,kj->ki", M_inv, rec.u - N)
    b_scale = np.linalg.cond(M)[:, None] * np.einsum(
        "kij,kj->ki", np.abs(M_inv), np.abs(rec.u - N) + tau_scale
    )
    A, B_rate, B_acc = (np.abs(np.array(p[key])) for key in ("A", "B_rate", "B_acc"))
    x_scale = (
        np.einsum("ijl,kil->kij", A, np.abs(rec.x))
        + B_rate * np.abs(dq)[:, :, None]
        + B_acc * (np.abs(b) + b_scale)[:, :, None]
    )
    assert np.all(np.abs(out[:, 3 * n :].reshape(K, n, k) - rec.x_next) <= ROUNDING * x_scale)
    if settings.torque_limits is not None:
        assert np.mean(rec.u != rec.tau) > 0.01
