"""Certificate files for condition (15): written atomically, re-checked with numpy and fractions.

A certificate is an ``.npz`` file (``numpy.load``, no pickle) with

``M``, ``M_bar``
    the sampled actual and model inertias, shape ``(K, n, n)``;
``alpha``, ``mu``, ``nu``, ``n``
    ``(alpha_1, ..., alpha_nu)``, the observer gain, the model order, the number of joints;
``found``, ``status``, ``proof``, ``set``, ``description``, ``reserve``
    whether ``P`` is present, the search's verdict and the kind of proof, the set's name and
    the pairs it contains, and the reserve: ``P A + A^T P <= -(1 + reserve) I`` on the
    samples;
``added``, ``dense`` (optional)
    when the search was refined (:class:`~imdob.robust.analysis.Refinement`): the indices of
    the samples of the ``dense``-sample verification set appended to the set's own samples,
    so that ``imdob lmi --check`` rebuilds the same pairs;

and one proof:

``P`` (``proof = "certificate"``)
    ``P_psi``, shape ``(N, N)``, ``N = n (nu + 1)``: condition (15) holds on every pair;
``Z_factor``, ``Z_samples`` (``proof = "dual"``)
    factors ``V_k`` (``(len(Z_samples), N, N)``) of dual matrices ``Z_k = V_k V_k^T >= 0`` on
    those samples with ``G = sum_k (A_k Z_k + Z_k A_k^T) > 0``: no ``P >= 0``, ``P != 0``
    satisfies ``P A_k + A_k^T P <= 0`` on them (``0 < tr(P G) = sum_k tr((P A_k + A_k^T P)
    Z_k) <= 0``), so (15) fails (:mod:`imdob.robust.lyapunov` derives the alternative);
``H``, ``H_sample`` (``proof = "non_hurwitz"``)
    ``H = H^T`` with ``H A + A^T H > 0`` for ``A = A_psi`` of that sample and a positive
    eigenvalue: by the inertia theorem ``A`` has an eigenvalue in the right half-plane, and no
    ``P > 0`` with ``P A + A^T P < 0`` exists for it. This proof is checked in exact rational
    arithmetic (:func:`witness_holds`): ``A`` is eq. (14) of the stored numbers with ``M^-1``
    and ``M_bar^-1`` exact, ``H A + A^T H`` is formed exactly and rounded once, and ``v^T H v >
    0`` is evaluated exactly for an eigenvector ``v``. A floating-point ``A_psi`` has entries
    of size ``mu`` whose rounding moves its ``O(1)`` eigenvalues by ``eps mu`` (``mu = 1e20``:
    by ``1e4``), so a witness checked against it would prove nothing.

:func:`check_certificate` rebuilds ``A_psi`` of eq. (14) from ``M``, ``M_bar``, ``alpha``,
``mu`` with :func:`numpy.kron` (this module imports nothing from imdob) and checks the proof
the file holds. Definiteness is decided in floating point with a margin: each matrix is
equilibrated by powers of two from its own diagonal (exact, and harmless to the sign of
its eigenvalues by Sylvester's law of inertia), and its extreme eigenvalue must clear a bound
on the rounding error of forming it (``8 N eps`` times the equilibrated ``|P| |A|``-type
product). Certificates for ``nu >= 15`` have entries spread over thirty decades; without the
equilibration the check would test round-off.

A file that cannot be read as such a certificate (not an ``.npz``, a missing or non-numeric
array, ``M`` not symmetric positive definite, ...) raises :class:`CertificateFormatError`.
A readable file whose proof does not check (tampered numbers, a ``P`` of the wrong size,
pairs of another set) returns ``holds = False`` with the worst sample.
"""

from __future__ import annotations

import zipfile
from fractions import Fraction
from pathlib import Path
from typing import Any

import numpy as np

_EPS = float(np.finfo(float).eps)


class CertificateFormatError(ValueError):
    """The file is not a readable condition-(15) certificate (one line, for the user)."""


def a_psi(M: np.ndarray, M_bar: np.ndarray, alpha: np.ndarray, mu: float) -> np.ndarray:
    """Eq. (14) written out with ``numpy.kron``, independent of
    :mod:`imdob.observer.fast_matrix`."""
    n, nu = M.shape[0], len(alpha)
    M_inv, M_bar_inv = np.linalg.inv(M), np.linalg.inv(M_bar)
    shift = np.eye(nu, k=1)  # A_nu
    c_row = np.eye(1, nu)  # C_nu
    alpha_fl = np.asarray(alpha, dtype=float)[::-1].reshape(nu, 1)
    return np.block(
        [
            [np.kron(np.eye(n), shift), mu * np.kron(np.eye(n), alpha_fl)],
            [-np.kron(M_inv, c_row), -mu * (M_inv + M_bar_inv)],
        ]
    )


#: A matrix held exactly: its columns, each as ``{row: value}`` of its non-zero entries.
ExactColumns = list[dict[int, Fraction]]


def exact_a_psi(M: np.ndarray, M_bar: np.ndarray, alpha: np.ndarray, mu: float) -> ExactColumns:
    """Eq. (14) of one pair in exact rational arithmetic (``M^-1``, ``M_bar^-1`` exact).

    Every float is a rational number, so this is ``A_psi`` of the stored numbers without any
    rounding; returned by columns with their non-zero entries (the matrix is sparse).
    """
    n, nu = M.shape[0], len(alpha)
    M_inv, M_bar_inv = _exact_inverse(M), _exact_inverse(M_bar)
    m = Fraction(float(mu))
    alpha_fl = [Fraction(float(a)) for a in np.asarray(alpha, dtype=float)[::-1]]
    columns: ExactColumns = [{} for _ in range(n * (nu + 1))]
    for i in range(n):
        for r in range(1, nu):  # I_n (x) A_nu
            columns[i * nu + r][i * nu + r - 1] = Fraction(1)
        for r, a in enumerate(alpha_fl):  # mu (I_n (x) alpha^fl)
            if a:
                columns[n * nu + i][i * nu + r] = m * a
        for j in range(n):  # -(M^-1 (x) C_nu) and -mu (M^-1 + M_bar^-1)
            if M_inv[i][j]:
                columns[j * nu][n * nu + i] = -M_inv[i][j]
            if M_inv[i][j] + M_bar_inv[i][j]:
                columns[n * nu + j][n * nu + i] = -m * (M_inv[i][j] + M_bar_inv[i][j])
    return columns


def exact_columns(A: np.ndarray) -> ExactColumns:
    """A float matrix held exactly (each float is a rational number)."""
    return [{i: Fraction(float(v)) for i, v in enumerate(col) if v} for col in np.asarray(A).T]


def witness_holds(H: np.ndarray, A: ExactColumns) -> tuple[bool, float, float]:
    """Does ``H`` prove, by the inertia theorem, that the exact matrix ``A`` is not Hurwitz?

    ``S = (H + H^T) / 2`` and ``Y = S A + A^T S`` are formed exactly; ``Y`` is rounded once
    to floats and must be positive definite beyond the rounding bound of :func:`_definite`;
    ``S`` must have ``v^T S v > 0`` (exactly) for ``v`` the float eigenvector of the largest
    eigenvalue of ``S`` equilibrated by powers of two (its entries span ``mu^2``; unscaled,
    that eigenvector is round-off). Then ``A`` has an eigenvalue in the open right half-plane.

    Returns
    -------
    tuple
        ``(holds, lambda_min(Y), v^T S v / v^T v)``, the last two as floats (the last is a
        lower bound on ``lambda_max(S)``).
    """
    N = len(A)
    H = np.asarray(H, dtype=float)
    S = [[(Fraction(float(H[i, j])) + Fraction(float(H[j, i]))) / 2 for j in range(N)]
         for i in range(N)]  # fmt: skip
    SA = [[sum((S[i][k] * a for k, a in A[j].items()), Fraction(0)) for j in range(N)]
          for i in range(N)]  # fmt: skip
    Y = np.array([[float(SA[i][j] + SA[j][i]) for j in range(N)] for i in range(N)])
    lyapunov_ok, y_min = _definite(Y, np.abs(Y))
    S_float = np.array([[float(v) for v in row] for row in S])
    diag = np.abs(np.diagonal(S_float))
    e = np.exp2(np.round(-0.5 * np.log2(np.where(diag > 0, diag, 1.0))))
    _, V = np.linalg.eigh(e[:, None] * S_float * e[None, :])  # same inertia (Sylvester)
    v = [Fraction(float(x)) for x in e * V[:, -1]]
    quadratic = sum((v[i] * S[i][j] * v[j] for i in range(N) for j in range(N)), Fraction(0))
    top = float(quadratic / sum((x * x for x in v), Fraction(0)))  # a lower bound on lambda_max
    return bool(lyapunov_ok and quadratic > 0), y_min, top


def _exact_inverse(M: np.ndarray) -> list[list[Fraction]]:
    """The inverse of a float matrix in exact rational arithmetic (Gauss-Jordan)."""
    n = M.shape[0]
    rows = [[Fraction(float(v)) for v in M[i]] + [Fraction(int(i == j)) for j in range(n)]
            for i in range(n)]  # fmt: skip
    for c in range(n):
        pivot = next(r for r in range(c, n) if rows[r][c])  # M is positive definite
        rows[c], rows[pivot] = rows[pivot], rows[c]
        head = rows[c][c]
        rows[c] = [v / head for v in rows[c]]
        for r in range(n):
            if r != c and rows[r][c]:
                factor = rows[r][c]
                rows[r] = [v - factor * w for v, w in zip(rows[r], rows[c], strict=True)]
    return [row[n:] for row in rows]


def check_certificate(path: str | Path) -> dict[str, Any]:
    """Re-check a certificate file with numpy only.

    Parameters
    ----------
    path : str or Path
        A certificate file written by ``imdob lmi --certificate`` (``.npz``).

    Returns
    -------
    dict
        ``proof`` (``"certificate"``, ``"dual"``, ``"non_hurwitz"`` or ``"none"``), ``claim``
        (in words), ``holds``, ``n_samples``, ``worst_sample`` and ``detail`` (why it holds
        or not), and per proof: ``P_symmetric``, ``P_min_eig``, ``worst_lmi_eig`` (``max_k
        lambda_max(P A_k + A_k^T P + I)``) for ``P``; ``G_min_eig`` (of the equilibrated
        ``G``) for ``Z``; ``H_max_eig`` for ``H``. With no proof in the file, ``holds`` is
        False.

    Raises
    ------
    CertificateFormatError
        If the file cannot be read as a certificate.
    """
    return check_arrays(load_arrays(path))


def load_arrays(path: str | Path) -> dict[str, np.ndarray]:
    """The arrays of a certificate file (only :data:`MEMBERS`; each bounded by
    :data:`MAX_MEMBER_BYTES` from its zip header before it is inflated).

    Raises
    ------
    CertificateFormatError
        If the file cannot be read as a certificate, or an array is over the bound.
    """
    return _load(path)


def check_arrays(data: dict[str, np.ndarray]) -> dict[str, Any]:
    """:func:`check_certificate` on arrays already read (``M``, ``M_bar``, ``alpha``, ``mu``
    and the proof's arrays), e.g. a file's ``P`` against the pairs of another set."""
    M, M_bar, alpha, mu = _pairs(data)
    A = np.array([a_psi(Mk, Mbk, alpha, mu) for Mk, Mbk in zip(M, M_bar, strict=True)])
    base = {"n_samples": len(M)}
    if "P" in data:
        return base | _check_p(_matrix(data, "P"), A, _scalar(data, "reserve", 0.0))
    if "Z_factor" in data:
        return base | _check_dual(data, A)
    if "H" in data:
        return base | _check_witness(data, A)
    return base | {
        "proof": "none",
        "claim": "nothing: the search found no proof either way",
        "holds": False,
        "worst_sample": None,
        "detail": "the file holds no P, no dual matrices Z and no instability witness H",
    }


def _check_p(P: np.ndarray, A: np.ndarray, reserve: float) -> dict[str, Any]:
    claim = "P > 0 and P A + A^T P + I <= 0 on every stored pair (condition 15)"
    out: dict[str, Any] = {"proof": "certificate", "claim": claim}
    N = A.shape[1]
    if P.shape != (N, N):
        return out | _wrong_shape("P", P.shape, (N, N))
    symmetric = bool(np.array_equal(P, P.T))
    S = 0.5 * (P + P.T)
    positive, p_min = _definite(S, np.abs(S))
    eye = np.eye(N)
    values, ok = np.empty(len(A)), np.empty(len(A), dtype=bool)
    for k, Ak in enumerate(A):
        Y = S @ Ak + Ak.T @ S + eye
        bound = np.abs(S) @ np.abs(Ak) + np.abs(Ak.T) @ np.abs(S) + eye
        ok[k], low = _definite(-Y, bound)
        values[k] = -low
    candidates = np.flatnonzero(~ok) if not ok.all() else np.arange(len(A))
    worst = int(candidates[np.argmax(values[candidates])])
    holds = bool(symmetric and positive and ok.all())
    if not symmetric:
        detail = "P is not symmetric (condition 15 asks for P = P^T)"
    elif not positive:
        detail = f"P is not positive definite (smallest eigenvalue {p_min:.3g})"
    elif not ok.all():
        rounding = " (within the rounding bound of 0)" if values[worst] < 0 else ""
        detail = (
            f"P A + A^T P + I <= 0 fails at sample {worst}: largest eigenvalue "
            f"{values[worst]:.3g}{rounding}"
        )
    else:
        detail = (
            f"P > 0 (smallest eigenvalue {p_min:.3g}) and P A + A^T P + I <= "
            f"{values.max():.3g} < 0 on all {len(A)} pairs (reserve {reserve:g})"
        )
    return out | {
        "holds": holds,
        "worst_sample": worst,
        "detail": detail,
        "P_symmetric": symmetric,
        "P_min_eig": p_min,
        "worst_lmi_eig": float(values[worst]),
    }


def _check_dual(data: dict[str, np.ndarray], A: np.ndarray) -> dict[str, Any]:
    claim = "no P >= 0, P != 0 has P A + A^T P <= 0 on the stored pairs (dual matrices Z)"
    out: dict[str, Any] = {"proof": "dual", "claim": claim}
    V = _array(data, "Z_factor", 3)
    samples = _indices(data, "Z_samples", len(A))
    N = A.shape[1]
    if V.shape[1:] != (N, N) or len(V) != len(samples):
        return out | _wrong_shape("Z_factor", V.shape, (len(samples), N, N))
    Aa = A[samples]
    AV = Aa @ V
    G = (AV @ np.swapaxes(V, 1, 2)).sum(0)
    G = G + G.T
    bound = 2.0 * (np.abs(Aa) @ np.abs(V) @ np.abs(np.swapaxes(V, 1, 2))).sum(0)
    positive, g_min = _definite(G, bound, equilibrated=True)
    terms = np.array([np.linalg.eigvalsh(a @ z + z.T @ a.T)[0] for a, z in zip(AV, V, strict=True)])
    worst = int(samples[int(np.argmin(terms))])
    detail = (
        f"G = sum_k (A_k Z_k + Z_k A_k^T) over samples {samples.tolist()} is positive definite "
        f"(smallest eigenvalue of the equilibrated G {g_min:.3g})"
        if positive
        else f"G = sum_k (A_k Z_k + Z_k A_k^T) is not positive definite beyond rounding "
        f"(smallest eigenvalue of the equilibrated G {g_min:.3g}); the most negative term is "
        f"sample {worst}'s"
    )
    return out | {"holds": positive, "worst_sample": worst, "detail": detail, "G_min_eig": g_min}


def _check_witness(data: dict[str, np.ndarray], A: np.ndarray) -> dict[str, Any]:
    claim = "A_psi of one stored pair is not Hurwitz (inertia theorem), so no P exists"
    out: dict[str, Any] = {"proof": "non_hurwitz", "claim": claim}
    H = _matrix(data, "H")
    k = int(_indices(data, "H_sample", len(A))[0])
    N = A.shape[1]
    if H.shape != (N, N):
        return out | _wrong_shape("H", H.shape, (N, N))
    M, M_bar, alpha, mu = _pairs(data)
    holds, y_min, top = witness_holds(H, exact_a_psi(M[k], M_bar[k], alpha, mu))
    if holds:
        detail = (
            f"H A + A^T H > 0 (formed exactly from eq. (14) of the stored numbers; smallest "
            f"eigenvalue {y_min:.3g}) and v^T H v > 0 (exactly; largest eigenvalue of H "
            f"{top:.3g}): A_psi of sample {k} has an eigenvalue in the right half-plane"
        )
    else:
        detail = (
            f"H does not prove sample {k} unstable: H A + A^T H (formed exactly) has smallest "
            f"eigenvalue {y_min:.3g} (positive definite beyond rounding required), largest "
            f"eigenvalue of H {top:.3g} (positive required)"
        )
    return out | {"holds": holds, "worst_sample": k, "detail": detail, "H_max_eig": top}


def _definite(
    X: np.ndarray, bound: np.ndarray, *, equilibrated: bool = False
) -> tuple[bool, float]:
    """Is the symmetric ``X`` positive definite beyond rounding? And its smallest eigenvalue.

    ``bound`` is an elementwise bound on ``|X|`` up to the factor of the rounding error
    (``|P| |A| + |A^T| |P|`` for ``X = P A + A^T P``). ``X`` is equilibrated by powers of two
    from its diagonal; it is positive definite if the equilibrated smallest eigenvalue exceeds
    ``8 N eps`` times the equilibrated bound's norm. The value returned is ``lambda_min(X)``
    itself, from the equilibrated inverse (accurate in relative terms), or with
    ``equilibrated`` that of the equilibrated matrix (scale-free).
    """
    X = 0.5 * (X + X.T)
    N = len(X)
    diag = np.diagonal(X)
    if not np.all(diag > 0):
        k = int(np.argmin(diag))
        return False, float(min(np.linalg.eigvalsh(X)[0], diag[k]))
    e = np.exp2(np.round(-0.5 * np.log2(diag)))
    Xs = e[:, None] * X * e[None, :]
    low = float(np.linalg.eigvalsh(Xs)[0])
    ok = low > 8 * N * _EPS * float(np.linalg.norm(e[:, None] * bound * e[None, :], 2))
    if equilibrated:
        return ok, low
    if not ok:
        return False, float(np.linalg.eigvalsh(X)[0])
    inverse = e[:, None] * np.linalg.inv(Xs) * e[None, :]
    return True, 1.0 / float(np.linalg.eigvalsh(0.5 * (inverse + inverse.T))[-1])


def _wrong_shape(name: str, got: tuple[int, ...], want: tuple[int, ...]) -> dict[str, Any]:
    return {
        "holds": False,
        "worst_sample": None,
        "detail": f"{name} has shape {got}, but A_psi of the pairs checked needs {want}",
    }


# ------------------------------------------------------------------------------- reading
#: The arrays a certificate may hold; any other member of the archive is never read.
MEMBERS = (
    "M", "M_bar", "alpha", "mu", "nu", "n", "found", "status", "proof", "set", "description",
    "reserve", "samples", "scale_of_set", "added", "dense", "P", "Z_factor", "Z_samples", "H",
    "H_sample",
)  # fmt: skip
#: Most bytes one member may hold uncompressed (from its zip header, checked before inflating).
MAX_MEMBER_BYTES = 256 * 2**20
#: Most bytes all members read may hold together.
MAX_TOTAL_BYTES = 512 * 2**20
#: Most inertia pairs a certificate may hold (as ``imdob lmi`` may write).
MAX_PAIRS = 100_000


def _load(path: str | Path) -> dict[str, np.ndarray]:
    """The :data:`MEMBERS` of the archive, each checked against its zip header's uncompressed
    size and its ``.npy`` header before a byte of it is inflated; other members are skipped."""
    try:
        with zipfile.ZipFile(path) as archive:
            infos = {
                info.filename[:-4]: info
                for info in archive.infolist()
                if info.filename.endswith(".npy") and info.filename[:-4] in MEMBERS
            }
            total = sum(info.file_size for info in infos.values())
            for name, info in infos.items():
                if info.file_size > MAX_MEMBER_BYTES or total > MAX_TOTAL_BYTES:
                    raise CertificateFormatError(
                        f"certificate array {name!r} holds {info.file_size} bytes uncompressed "
                        f"(zip header; {total} for all arrays read), more than the "
                        f"{MAX_MEMBER_BYTES} per array and {MAX_TOTAL_BYTES} in all a "
                        "certificate may hold: not read"
                    )
            return {name: _member(archive, info, name) for name, info in infos.items()}
    except CertificateFormatError:
        raise
    except FileNotFoundError:
        raise CertificateFormatError(f"certificate file {str(path)!r} does not exist") from None
    except IsADirectoryError:
        raise CertificateFormatError(f"certificate {str(path)!r} is a directory") from None
    except (ValueError, OSError, EOFError, zipfile.BadZipFile, KeyError):
        raise CertificateFormatError(
            f"{str(path)!r} is not a certificate file (an .npz archive of arrays)"
        ) from None


def _member(archive: zipfile.ZipFile, info: zipfile.ZipInfo, name: str) -> np.ndarray:
    """One ``.npy`` member, its declared shape checked against its size before reading."""
    with archive.open(info) as stream:
        version = np.lib.format.read_magic(stream)
        if version == (1, 0):
            shape, fortran, dtype = np.lib.format.read_array_header_1_0(stream)
        elif version == (2, 0):
            shape, fortran, dtype = np.lib.format.read_array_header_2_0(stream)
        else:
            raise ValueError(f"npy format {version}")
        if dtype.hasobject:
            raise ValueError("object arrays are not read")
        count = 1
        for size in shape:
            count *= int(size)
        nbytes = count * dtype.itemsize
        if nbytes > info.file_size:
            raise CertificateFormatError(
                f"certificate array {name!r} declares shape {shape} ({nbytes} bytes) but its "
                f"member holds {info.file_size}"
            )
        data = stream.read(nbytes)
        if len(data) != nbytes:
            raise EOFError(name)
    array = np.frombuffer(data, dtype=dtype, count=count)
    return array.reshape(shape, order="F" if fortran else "C").copy()


def _array(data: dict[str, np.ndarray], key: str, ndim: int) -> np.ndarray:
    if key not in data:
        raise CertificateFormatError(f"certificate has no array {key!r}")
    value = data[key]
    if value.dtype.kind not in "biuf" or value.ndim != ndim:
        raise CertificateFormatError(
            f"certificate array {key!r} must be {ndim}-dimensional numbers, got "
            f"{value.dtype} with shape {value.shape}"
        )
    value = value.astype(float)
    if not np.all(np.isfinite(value)):
        raise CertificateFormatError(f"certificate array {key!r} has non-finite entries")
    return value


def _matrix(data: dict[str, np.ndarray], key: str) -> np.ndarray:
    return _array(data, key, 2)


def _scalar(data: dict[str, np.ndarray], key: str, default: float | None = None) -> float:
    if key not in data and default is not None:
        return default
    return float(_array(data, key, 0))


def _indices(data: dict[str, np.ndarray], key: str, count: int) -> np.ndarray:
    if key not in data:
        raise CertificateFormatError(f"certificate has no array {key!r}")
    value = np.atleast_1d(data[key])
    if value.dtype.kind not in "iu" or value.ndim != 1 or len(value) == 0:
        raise CertificateFormatError(f"certificate array {key!r} must hold sample indices")
    if value.min() < 0 or value.max() >= count:
        raise CertificateFormatError(
            f"certificate array {key!r} names samples outside 0..{count - 1}"
        )
    return value.astype(int)


def _pairs(data: dict[str, np.ndarray]) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
    M, M_bar = _array(data, "M", 3), _array(data, "M_bar", 3)
    alpha, mu = _array(data, "alpha", 1), _scalar(data, "mu")
    if M.shape != M_bar.shape or M.shape[0] == 0 or M.shape[1] != M.shape[2] or not M.shape[1]:
        raise CertificateFormatError(
            f"certificate arrays 'M' and 'M_bar' must both be (K, n, n), got {M.shape} and "
            f"{M_bar.shape}"
        )
    if M.shape[0] > MAX_PAIRS:
        raise CertificateFormatError(
            f"certificate must hold at most {MAX_PAIRS} inertia pairs, got {M.shape[0]}"
        )
    if len(alpha) == 0 or not mu > 0:
        raise CertificateFormatError("certificate needs a non-empty 'alpha' and 'mu' > 0")
    for name, stack in (("M", M), ("M_bar", M_bar)):
        if not np.allclose(stack, np.swapaxes(stack, 1, 2), rtol=1e-10, atol=0.0):
            raise CertificateFormatError(f"certificate array {name!r} is not symmetric")
        try:
            np.linalg.cholesky(stack)
        except np.linalg.LinAlgError:
            raise CertificateFormatError(
                f"certificate array {name!r} is not positive definite"
            ) from None
    return M, M_bar, alpha, mu
