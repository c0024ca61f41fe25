"""Bounded work and memory (issue 23, section 4): what a file or an option can ask for is
counted or measured before the work, and refused with one line and exit 2 past the bound."""

from __future__ import annotations

import io
import os
import time
import zipfile
from pathlib import Path

import numpy as np
import pytest

import imdob.robust.certificate as certificate
from imdob.campaign import execute
from imdob.campaign.spec import MAX_AXIS_VALUES, MAX_CASES
from imdob.cli import main
from imdob.plant.urdf import MAX_JOINTS, MAX_URDF_BYTES

DATA = Path(__file__).parents[1] / "data"


def run(capsys, *args):
    code = main([str(a) for a in args])
    out, err = capsys.readouterr()
    return code, out, err


def _one_line(code: int, out: str, err: str) -> None:
    assert code == 2 and out == "" and err.count("\n") == 1, (code, err)


# ------------------------------------------------------------------ campaign: count first
SCENARIO = "[simulation]\nt_final = 1.0\nsamples = 1001\n"


def _campaign(tmp_path: Path, body: str) -> Path:
    (tmp_path / "short.toml").write_text(SCENARIO)
    path = tmp_path / "c.toml"
    path.write_text('scenario = "short.toml"\n' + body)
    return path


@pytest.mark.parametrize("num", [MAX_CASES + 1, 10**7, 10**8, 10**12, 2**62])
@pytest.mark.parametrize("yes", [False, True])
def test_a_huge_range_is_refused_by_counting_first(capsys, tmp_path, num, yes):
    path = _campaign(
        tmp_path, f'[grid]\n"observer.internal_model.mu" = {{ low = 1, high = 100, num = {num} }}\n'
    )
    started = time.perf_counter()
    code, out, err = run(capsys, "campaign", path, "--out", tmp_path / "out", *(["--yes"] * yes))
    assert time.perf_counter() - started < 10  # the grid (10 GB at 1e8) is never built
    _one_line(code, out, err)
    if yes or num > MAX_AXIS_VALUES:
        assert f"have at most {MAX_AXIS_VALUES} values (counted first)" in err or (
            "counted before the grid is built" in err
        )
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize(
    "body",
    [
        # a product of axes, each small
        '[grid]\n"observer.internal_model.mu" = { low = 1, high = 100, num = 1001 }\n'
        '"observer.internal_model.sigma" = { low = 0.01, high = 0.1, num = 1000 }\n',
        # draws times the grid
        "samples = 100001\n[grid]\n"
        '"observer.internal_model.mu" = { low = 1, high = 100, num = 10 }\n'
        '[random]\n"plant.actual.payload" = { distribution = "uniform", low = 0, high = 0.5 }\n',
        # controllers multiply too
        'controllers = ["proposed", "chen"]\nsamples = 500001\n'
        '[random]\n"plant.actual.payload" = { distribution = "uniform", low = 0, high = 0.5 }\n',
    ],
)
def test_every_factor_of_the_case_count_is_counted_first(capsys, tmp_path, body):
    code, out, err = run(capsys, "campaign", _campaign(tmp_path, body), "--out", tmp_path / "o")
    _one_line(code, out, err)
    assert f"at most {MAX_CASES} cases without --yes" in err and "counted before" in err


# ------------------------------------------------------------------ campaign --workers
@pytest.mark.parametrize("workers", [0, -1, 4 * (os.cpu_count() or 1) + 1, 1000, 10**9])
def test_too_many_workers_are_refused_before_anything(capsys, tmp_path, workers):
    code, out, err = run(
        capsys, "campaign", tmp_path / "missing.toml", "--out", tmp_path / "o", "--workers", workers
    )
    _one_line(code, out, err)
    assert "--workers must be" in err and str(workers) in err


def test_the_worker_bound_is_four_per_core():
    cores = os.cpu_count() or 1
    execute.check_workers(execute.MAX_WORKERS_PER_CORE * cores)  # accepted
    with pytest.raises(Exception, match=f"at most 4 x the {cores} cores = {4 * cores}"):
        execute.check_workers(4 * cores + 1)


# ------------------------------------------------------------------ lmi --check
@pytest.fixture(scope="module")
def cert(tmp_path_factory) -> dict[str, np.ndarray]:
    path = tmp_path_factory.mktemp("cert") / "c.npz"
    assert main(["lmi", "--no-scale", "--certificate", str(path), "--json"]) == 0
    with np.load(path) as npz:
        return {k: npz[k] for k in npz.files}


def _write(path: Path, arrays: dict[str, np.ndarray], compressed: bool = False) -> Path:
    (np.savez_compressed if compressed else np.savez)(path, **arrays)
    return path


@pytest.mark.parametrize(
    "samples", [0, 1, certificate.MAX_PAIRS + 1, 3_000_000, 10**18, -5, 2.5, "many"]
)
@pytest.mark.parametrize("key", ["samples", "dense"])
def test_sample_counts_in_a_file_are_bounded(capsys, tmp_path, cert, samples, key):
    path = _write(tmp_path / "t.npz", {**cert, key: np.array(samples)})
    started = time.perf_counter()
    code, out, err = run(capsys, "lmi", "--check", path)
    assert time.perf_counter() - started < 10
    _one_line(code, out, err)
    assert f"the file's {key!r}" in err


def _opened(monkeypatch) -> list[str]:
    names: list[str] = []
    original = zipfile.ZipFile.open

    def spy(self, name, *args, **kwargs):
        names.append(name if isinstance(name, str) else name.filename)
        return original(self, name, *args, **kwargs)

    monkeypatch.setattr(zipfile.ZipFile, "open", spy)
    return names


def test_members_a_certificate_does_not_hold_are_never_inflated(monkeypatch, tmp_path, cert):
    junk = np.zeros(4 * 2**20 // 8)  # 4 MB of zeros, a few kB deflated
    path = _write(tmp_path / "t.npz", {**cert, "junk": junk, "more": junk}, compressed=True)
    opened = _opened(monkeypatch)
    data = certificate.load_arrays(path)
    assert "junk" not in data and "more" not in data
    assert "junk.npy" not in opened and "more.npy" not in opened
    assert set(data) == set(cert)


@pytest.mark.parametrize("member", certificate.MEMBERS)
def test_an_oversized_member_is_refused_from_its_zip_header(
    capsys, monkeypatch, tmp_path, cert, member
):
    """Each member a certificate may hold, inflated to more than the bound: refused before
    any member is inflated (the bound is lowered here; the real one is 256 MB)."""
    monkeypatch.setattr(certificate, "MAX_MEMBER_BYTES", 2**20)
    path = _write(tmp_path / "t.npz", {**cert, member: np.zeros(2**18 + 1)}, compressed=True)
    assert path.stat().st_size < 2**20 // 4
    opened = _opened(monkeypatch)
    code, out, err = run(capsys, "lmi", "--check", path)
    _one_line(code, out, err)
    assert f"array {member!r} holds" in err and "zip header" in err
    assert opened == []


def test_a_declared_shape_larger_than_the_member_is_refused(capsys, tmp_path, cert):
    path = _write(tmp_path / "t.npz", {k: v for k, v in cert.items() if k != "P"})
    with zipfile.ZipFile(path, "a") as archive:  # a header asking for 3.9 TB
        header = np.lib.format.header_data_from_array_1_0(np.zeros((2, 7, 7)))
        header["shape"] = (10**10, 7, 7)
        stream = io.BytesIO()
        np.lib.format.write_array_header_1_0(stream, header)
        archive.writestr("P.npy", stream.getvalue() + b"\0" * 64)
    code, out, err = run(capsys, "lmi", "--check", path)
    _one_line(code, out, err)
    assert "declares shape" in err


def test_a_file_with_more_pairs_than_the_limit_is_refused(capsys, monkeypatch, tmp_path, cert):
    monkeypatch.setattr(certificate, "MAX_PAIRS", len(cert["M"]) - 1)
    code, out, err = run(capsys, "lmi", "--check", _write(tmp_path / "t.npz", cert))
    _one_line(code, out, err)
    assert f"at most {len(cert['M']) - 1} inertia pairs" in err


# ------------------------------------------------------------------ URDF size and joints
pytest.importorskip("pinocchio")


def _chain(n: int) -> str:
    parts = ['<?xml version="1.0"?>', f'<robot name="chain{n}">', '<link name="base"/>']
    previous = "base"
    for i in range(1, n + 1):
        parts.append(
            f'<joint name="j{i}" type="revolute"><parent link="{previous}"/>'
            f'<child link="l{i}"/><origin xyz="0.1 0 0" rpy="0 0 0"/>'
            f'<axis xyz="0 {i % 2} {1 - i % 2}"/>'
            '<limit lower="-2.5" upper="2.5" effort="50" velocity="3"/></joint>'
            f'<link name="l{i}"><inertial><origin xyz="0.05 0 0" rpy="0 0 0"/>'
            '<mass value="1.0"/><inertia ixx="0.001" ixy="0" ixz="0" iyy="0.002" iyz="0" '
            'izz="0.002"/></inertial></link>'
        )
        previous = f"l{i}"
    return "\n".join([*parts, "</robot>"])


@pytest.mark.parametrize("n", [MAX_JOINTS + 1, 30, 60])
@pytest.mark.parametrize("command", ["loop", "lmi", "simulate", "scenario"])
def test_an_arm_with_too_many_joints_is_refused_up_front(capsys, tmp_path, n, command):
    path = tmp_path / "chain.urdf"
    path.write_text(_chain(n))
    started = time.perf_counter()
    code, out, err = run(capsys, command, "--robot", path)
    assert time.perf_counter() - started < 10
    _one_line(code, out, err)
    assert f"at most {MAX_JOINTS} revolute or prismatic joints" in err and f"with {n}" in err


def test_an_arm_at_the_joint_bound_is_built(tmp_path):
    from imdob.plant.urdf import UrdfArm

    path = tmp_path / "chain.urdf"
    path.write_text(_chain(MAX_JOINTS))
    assert UrdfArm.from_urdf(path).n == MAX_JOINTS


@pytest.mark.parametrize("extra", [1, 2**20, 90 * 2**20])
def test_a_urdf_above_the_size_bound_is_refused_before_reading(
    capsys, monkeypatch, tmp_path, extra
):
    path = tmp_path / "big.urdf"
    with open(path, "wb") as stream:  # sparse: the size is there, the bytes are not read
        stream.truncate(MAX_URDF_BYTES + extra)
    read: list[str] = []
    original = Path.read_text

    def spy(self, *args, **kwargs):
        read.append(str(self))
        return original(self, *args, **kwargs)

    monkeypatch.setattr(Path, "read_text", spy)
    code, out, err = run(capsys, "scenario", "--robot", path)
    _one_line(code, out, err)
    assert f"at most {MAX_URDF_BYTES} bytes" in err and str(path) not in read


@pytest.mark.parametrize(
    "added", [np.array([-1]), np.array([10**9]), np.array([0, 0]), np.array([[1]]), np.array([0.5])]
)
def test_refinement_indices_in_a_file_are_bounded(capsys, tmp_path, cert, added):
    dense = np.array(int(cert.get("dense", 285)) if "dense" in cert else 285)
    path = _write(tmp_path / "t.npz", {**cert, "added": added, "dense": dense})
    code, out, err = run(capsys, "lmi", "--check", path)
    _one_line(code, out, err)
    assert "the file's 'added'" in err
