r"""VACKF: the velocity-adaptive cubature Kalman filter of SocialTrack (paper §3.C, Eq. 3-6).

A drop-in replacement for the hosts' linear Kalman filters (boxmot ``KalmanFilterXYAH`` / ``KalmanFilterXYWH``,
ultralytics' and the official ``KalmanFilter``): same method names and signatures, batched over tracks.

State (9): the host's 8 states in the host's order, then a scalar acceleration at index 8.
``measurement="xyah"`` (ByteTrack): ``[x, y, a, h, vx, vy, va, vh, acc]``; ``"xywh"`` (BoT-SORT):
``[x, y, w, h, vx, vy, vw, vh, acc]``. Units: pixels (a unitless), per frame; ``acc`` in pixels / frame^2 along
the centre velocity's heading (signed; it never turns the heading). With boxmot's ``time_unit="seconds"`` read
"second" for "frame" (the Eq. 3 constants are converted with boxmot's ``reference_dt_s``).

Transition f over a step ``dt`` (1 frame unless the host passes ``dt=``), ``tau = config.accel_threshold``,
``lam = config.accel_decay_rate``, ``u`` the unit heading of the prior mean velocity (0 when standing)::

    a~ = 0 if |a| <= tau else a                                      (Eq. 3 dead zone)
    phi1 = (1 - exp(-lam dt)) / lam,   phi2 = (dt - phi1) / lam       (-> dt, dt^2/2 for lam = 0)
    (x, y) += v dt + a~ phi2 u,   v += a~ phi1 u,   sizes += size velocities * dt
    a <- a~ exp(-lam dt)                                             (Eq. 3 decay)

The time update is the third-degree cubature rule of Eq. 4 (18 points; closed form, the heading being the
mean's, ``VACKF._predict_closed``). The measurement ``h(x) = x[:4]`` is linear, so Eq. 5-6 are the linear Kalman
update. Noise: the hosts' P0, Q and R on the first 8 states (``std_weight_position`` 1/20 and
``std_weight_velocity`` 1/160 of the box size, NSA confidence scaling, boxmot's ``KalmanNoiseConfig``); the
acceleration adds ``Q_aa = (sigma_a r)^2`` per step and starts with std ``ACC_INIT_FACTOR sigma_a r``
(``sigma_a = config.std_weight_acceleration``, ``r`` the box scale along the heading). ``adaptive=False`` drops
the acceleration (b = 0, ``Q_aa = 0``): the first 8 states then reproduce the host filter.

Constant noise (``fixed_noise=(p0, q, r)``): P0, Q and R of the 8 host states are the given diagonals,
whatever the box size; the acceleration keeps its own noise above (``sigma_a * r``, the state is VACKF's, not
the host's). Used for roboflow ``trackers``' ``ByteTrackTracker``, whose filter runs
on corners ``[x1, y1, x2, y2]`` with R = 0.1 I, Q = 0.01 I and P0 = I: the change of coordinates
``T: (x1, y1, x2, y2) -> (cx, cy, w, h)`` is linear and commutes with the constant-velocity transition, so that
filter *is* the xywh filter with ``T R T^T`` = diag(0.05, 0.05, 0.2, 0.2) and ``T Q T^T``, ``T P0 T^T`` alike
(the adapter's ``TRACKERS_BYTETRACK_NOISE``; tests/motion/test_vackf_trackers_equivalence.py checks it against the
host's own estimator).

API: ``VACKF(measurement="xyah", adaptive=True, *, config=None, noise_config=None)``; ``initiate(z)``,
``predict(mean, cov, dt=None)``, ``multi_predict(means, covs, dt=None)`` (``multi_predict_own``: the same for
states the filter produced, without re-checking their positive definiteness), ``project(mean, cov, confidence)``,
``update(mean, cov, z, confidence)``, ``multi_update``, ``update_position(means, covs, centres, noise_scale)``
(the GMCS / STMP pseudo-update; ``update_position_own`` likewise for the filter's own states),
``gating_distance(...)``. Instances hash by identity (boxmot groups tracks by filter). Derivations and the measurements behind the heading and the dead-zone rule: docs/vackf.md.

Inputs: every method refuses with a ``ValueError`` a mean or covariance with a NaN / inf, a mean with a size <= 0,
and a covariance that is not symmetric (to ``PD_SYMMETRY_TOL`` of its largest variance) or not positive definite (a
variance <= 0, or a failed Cholesky factorisation with a smallest eigenvalue below ``-PD_EIGEN_TOL`` times the
largest); a batch names the offending track. The two ``*_own`` methods skip only the positive-definiteness check.
``adaptive`` must be a bool (``TypeError``).
"""
from __future__ import annotations

import math
from numbers import Real
from typing import Any

import numpy as np
from scipy.linalg.lapack import dposv as _dposv
from scipy.linalg.lapack import dpotrf as _dpotrf

import socialtrack_plugins.kernels as _kernels
from socialtrack_plugins.config import SocialTrackConfig
from socialtrack_plugins.motion.cmc import camera_motion  # noqa: F401  (old home of the name; lives in motion.cmc)
from socialtrack_plugins.motion.cubature import _sym, cubature_transform, robust_cholesky

__all__ = ["VACKF", "camera_motion", "ACC_INIT_FACTOR", "MIN_SIZE"]

#: P0 std of the acceleration in units of one step of its process-noise std (see module docstring)
ACC_INIT_FACTOR = 1.0
#: boxmot clamps the two size entries of the mean (a, h) / (w, h) at this value after every step
MIN_SIZE = 1e-4

_XYAH_POS_CONST = 1e-2  # host constants for the aspect ratio (P0 / Q position entry)
_XYAH_VEL_CONST = 1e-5  # (P0 / Q velocity entry)
_XYAH_MEAS_CONST = 1e-1  # (R entry)
_NO_FIXED_R = np.zeros(0)  # (kernels.update_position_checked: no fixed R)
_DIAG4 = np.arange(4)
#: what the compiled kernels take for the fixed-noise vectors of a filter without ``fixed_noise``
_NO_FIXED = np.zeros(9)

_SQRT9 = 3.0

#: a covariance is accepted when it is symmetric to this fraction of its largest variance ...
PD_SYMMETRY_TOL = 1e-6
#: ... and positive definite: its Cholesky factorisation succeeds, or else (a rounding-level loss of definiteness,
#: which the filter's own factorisations repair) its smallest eigenvalue is at least -PD_EIGEN_TOL times its largest
PD_EIGEN_TOL = 1e-9


class _Noise:
    """The five multipliers and the time unit of a boxmot ``KalmanNoiseConfig`` (duck-typed; None = default)."""

    __slots__ = ("pp", "pv", "ms", "ip", "iv", "seconds", "ref")

    def __init__(self, cfg: Any) -> None:
        get = (lambda n, d: d) if cfg is None else (lambda n, d: getattr(cfg, n, d))
        vals = {}
        for attr, name in (
            ("pp", "process_position_scale"),
            ("pv", "process_velocity_scale"),
            ("ms", "measurement_noise_scale"),
            ("ip", "initial_position_scale"),
            ("iv", "initial_velocity_scale"),
            ("ref", "reference_dt_s"),
        ):
            v = get(name, 1.0 if attr != "ref" else 1.0 / 30.0)
            if isinstance(v, bool) or not isinstance(v, Real) or not math.isfinite(float(v)) or float(v) <= 0:
                raise ValueError(f"noise_config.{name} must be a finite positive real; got {v!r}")
            vals[attr] = float(v)
        unit = get("time_unit", "frames")
        if unit not in ("frames", "seconds"):
            raise ValueError(f"noise_config.time_unit must be 'frames' or 'seconds'; got {unit!r}")
        for k, v in vals.items():
            setattr(self, k, v)
        self.seconds = unit == "seconds"


def _validate_dt(dt: Any) -> float | None:
    if dt is None:
        return None
    if isinstance(dt, (bool, np.bool_)) or not isinstance(dt, Real):
        raise ValueError(f"dt must be a finite, strictly positive real scalar; got {dt!r}")
    dt = float(dt)
    if not math.isfinite(dt) or dt <= 0.0:
        raise ValueError(f"dt must be a finite, strictly positive real scalar; got {dt!r}")
    return dt


class VACKF:
    """Velocity-adaptive cubature Kalman filter with a host face (see the module docstring for the model).

    Parameters
    ----------
    measurement : ``"xyah"`` (ByteTrack hosts) or ``"xywh"`` (BoT-SORT hosts).
    adaptive : ``True`` for VACKF, ``False`` for the constant-velocity special case (= the host filter).
    config : :class:`SocialTrackConfig` (or a preset name); ``None`` = the "paper" preset. The one source of the
        Eq. 3 constants and noise weights (validated there).
    noise_config : a boxmot ``KalmanNoiseConfig`` (or ``None``); its scales are applied as boxmot does.
    std_weight_position, std_weight_velocity : deprecated overrides of the config fields ``std_weight_position``,
        ``std_weight_velocity``; pass ``config=SocialTrackConfig(...)`` instead.
    fixed_noise : ``None`` (the scale-aware host noise) or ``(initial, process, measurement)``: constant
        variances of the 8 host states (P0, Q per frame) and of the 4 measured ones (R) in this face's
        coordinates, for hosts whose filter does not scale its noise with the box (module docstring, "Noise").
    own_states : ``True`` for a filter that only ever sees states it produced itself (a patched tracker's filter:
        its tracks are initiated, predicted, updated and camera-warped by it and the adapter). Then ``update``
        checks shapes, finiteness and sizes of its input as always, but does not re-check that the covariance is
        positive definite (``update`` keeps it so; ``predict``, ``multi_update`` and the other public methods
        check as always). Default ``False``: every input is checked.
    """

    ndim = 4
    dim_z = 4
    dim_x = 9
    #: use the closed-form evaluation of the cubature rule where it exists (tests switch it off to compare)
    _closed_form = True

    def __init__(
        self,
        measurement: str = "xyah",
        adaptive: bool = True,
        *,
        config: SocialTrackConfig | None = None,
        noise_config: Any = None,
        std_weight_position: float | None = None,
        std_weight_velocity: float | None = None,
        fixed_noise: Any = None,
        own_states: bool = False,
    ) -> None:
        if measurement not in ("xyah", "xywh"):
            raise ValueError(f"measurement must be 'xyah' or 'xywh'; got {measurement!r}")
        if not isinstance(adaptive, (bool, np.bool_)):
            raise TypeError(f"adaptive must be True (VACKF) or False (the constant-velocity filter); got {adaptive!r}")
        config = SocialTrackConfig.coerce(config)
        overrides = {k: v for k, v in (("std_weight_position", std_weight_position),
                                       ("std_weight_velocity", std_weight_velocity))
                     if v is not None}
        if overrides:
            import warnings

            warnings.warn(f"VACKF keyword overrides {sorted(overrides)} are deprecated; pass "
                          "config=SocialTrackConfig(...) with those fields", DeprecationWarning, stacklevel=2)
            config = config.replace(**overrides)  # validated by SocialTrackConfig
        self.measurement = measurement
        self.own_states = bool(own_states)
        self._xyah = measurement == "xyah"
        self.adaptive = bool(adaptive)
        self.config = config
        self.noise_config = noise_config
        self._noise = _Noise(noise_config)
        self._std_weight_position = float(config.std_weight_position)
        self._std_weight_velocity = float(config.std_weight_velocity)
        self._std_weight_acceleration = float(config.std_weight_acceleration)
        nz = self._noise
        # Eq. 3 constants in the filter's time unit
        ref = nz.ref if nz.seconds else 1.0
        self.accel_threshold = float(config.accel_threshold) / ref**2
        self.accel_decay_rate = float(config.accel_decay_rate) / ref
        # diagonal scale vectors for Q (discrete / continuous) and P0, in the time unit
        self._q_disc = np.array([nz.pp] * 4 + [nz.pv] * 5)
        if nz.seconds:
            self._q_cont = np.array([nz.pp / ref] * 4 + [nz.pv / ref**3] * 4 + [nz.pv / ref**5])
            self._p0 = np.array([nz.ip] * 4 + [nz.iv / ref**2] * 4 + [nz.iv / ref**4])
        else:
            self._q_cont = self._q_disc
            self._p0 = np.array([nz.ip] * 4 + [nz.iv] * 5)
        self._r_scale = nz.ms * float(config.measurement_noise_scale)  # SocialTrackConfig.measurement_noise_scale
        self._A_cache: dict[float, tuple[np.ndarray, np.ndarray]] = {}
        # coefficient vectors of the host process variances: q = h^2 * _qc_h (+ w^2 * _qc_w) + _qc_0
        sp2, sv2 = self._std_weight_position**2, self._std_weight_velocity**2
        if self._xyah:
            sa2 = self._std_weight_acceleration**2 if self.adaptive else 0.0
            self._qc_h = np.array([sp2, sp2, 0, sp2, sv2, sv2, 0, sv2, sa2])
            self._qc_w = np.zeros(9)
            self._qc_0 = np.array([0, 0, _XYAH_POS_CONST**2, 0, 0, 0, _XYAH_VEL_CONST**2, 0, 0.0])
        else:
            self._qc_w = np.array([sp2, 0, sp2, 0, sv2, 0, sv2, 0, 0.0])
            self._qc_h = np.array([0, sp2, 0, sp2, 0, sv2, 0, sv2, 0.0])
            self._qc_0 = np.zeros(9)
        self._diag9 = np.arange(9)
        self.fixed_noise = None if fixed_noise is None else _check_fixed_noise(fixed_noise)
        self._fixed_q9 = self._fixed_r = _NO_FIXED  # (placeholders the compiled kernels take)
        if self.fixed_noise is not None:
            p0, q, r = self.fixed_noise
            self._fixed_q9 = np.append(q, 0.0)  # + the acceleration's (sigma_a r)^2 when adaptive
            self._fixed_p0 = p0
            self._fixed_r = r

    # identity hash / equality (boxmot groups tracks by their filter object)
    __hash__ = object.__hash__

    def __repr__(self) -> str:
        return f"VACKF(measurement={self.measurement!r}, adaptive={self.adaptive})"

    # ------------------------------------------------------------------ validation
    def _size_names(self) -> tuple[str, str]:
        return ("aspect ratio a", "height h") if self._xyah else ("width w", "height h")

    def _check_z(self, z: Any, name: str = "measurement") -> np.ndarray:
        z = np.asarray(z, dtype=np.float64)
        if z.shape != (4,):
            raise ValueError(f"{name} must have shape (4,) ({self.measurement}); got {z.shape}")
        if not np.isfinite(z).all():
            raise ValueError(f"{name} contains NaN or inf: {z}")
        if not (z[2] > 0 and z[3] > 0):
            a, b = self._size_names()
            raise ValueError(f"{name}: {a} and {b} must be > 0; got {z[2]!r}, {z[3]!r}")
        return z

    def _check_zs(self, zs: Any, n: int, name: str = "measurements") -> np.ndarray:
        zs = np.asarray(zs, dtype=np.float64)
        if zs.shape != (n, 4):
            raise ValueError(f"{name} must have shape ({n}, 4); got {zs.shape}")
        if not np.isfinite(zs).all():
            raise ValueError(f"{name} contain NaN or inf")
        if not ((zs[:, 2] > 0).all() and (zs[:, 3] > 0).all()):
            a, b = self._size_names()
            raise ValueError(f"{name}: {a} and {b} must be > 0")
        return zs

    def _check_state(self, mean: Any, cov: Any) -> tuple[np.ndarray, np.ndarray]:
        mean = np.asarray(mean, dtype=np.float64)
        cov = np.asarray(cov, dtype=np.float64)
        if mean.shape != (9,):
            raise ValueError(f"mean must have shape (9,) (8 host states + acceleration); got {mean.shape}")
        if cov.shape != (9, 9):
            raise ValueError(f"covariance must have shape (9, 9); got {cov.shape}")
        if not (np.isfinite(mean).all() and np.isfinite(cov).all()):
            raise ValueError("mean or covariance contains NaN or inf")
        if not (mean[2] > 0 and mean[3] > 0):
            a, b = self._size_names()
            raise ValueError(f"mean: {a} and {b} must be > 0; got {mean[2]!r}, {mean[3]!r}")
        _check_pd1(cov)
        return mean, cov

    def _check_states(self, means: Any, covs: Any, pd: bool = True) -> tuple[np.ndarray, np.ndarray]:
        """Shapes, finiteness, sizes > 0 and (``pd``) symmetric positive-definite covariances of a batch."""
        means = np.asarray(means, dtype=np.float64)
        covs = np.asarray(covs, dtype=np.float64)
        if means.ndim != 2 or means.shape[1] != 9:
            raise ValueError(f"means must have shape (N, 9); got {means.shape}")
        if covs.shape != (means.shape[0], 9, 9):
            raise ValueError(f"covariances must have shape ({means.shape[0]}, 9, 9); got {covs.shape}")
        if means.shape[0] and math.isfinite(means.sum() + covs.sum()) and means[:, 2:4].min() > 0:
            if pd:
                _check_pd(covs)
            return means, covs  # fast path (a NaN / inf anywhere makes the sum non-finite)
        if not (np.isfinite(means).all() and np.isfinite(covs).all()):
            raise ValueError("means or covariances contain NaN or inf")
        if not ((means[:, 2] > 0).all() and (means[:, 3] > 0).all()):
            a, b = self._size_names()
            raise ValueError(f"means: {a} and {b} must be > 0")
        if pd:
            _check_pd(covs)
        return means, covs

    @staticmethod
    def _check_confidence(confidence: Any) -> float:
        if confidence is None:
            return 0.0
        c = float(confidence)
        if not (0.0 <= c <= 1.0):
            raise ValueError(f"confidence must be in [0, 1] or None; got {confidence!r}")
        return c

    # ------------------------------------------------------------------ noise models
    def _r_factor(self, confidence: Any) -> float:
        """The factor on the host R of one update: ``noise_config``'s scale (and ``measurement_noise_scale``), NSA's
        ``(1 - confidence)^2`` for a confidence other than None / 0 (checked)."""
        if confidence is None or confidence == 0.0:
            return self._r_scale
        return (1.0 - self._check_confidence(confidence)) ** 2 * self._r_scale

    def _scales(self, means: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Host scale of the x- and y-like entries: (h, h) for xyah, (w, h) for xywh. Shapes (N,)."""
        h = means[:, 3]
        return (h, h) if self._xyah else (means[:, 2], h)

    def _acc_scale(self, means: np.ndarray) -> np.ndarray:
        """r of the module docstring: the box scale along the heading."""
        if self._xyah:
            return means[:, 3]
        w, h = means[:, 2], means[:, 3]
        vx, vy = means[:, 4], means[:, 5]
        s2 = vx * vx + vy * vy
        r2 = np.where(s2 > 0, (w * w * vx * vx + h * h * vy * vy) / np.maximum(s2, 1e-300), 0.5 * (w * w + h * h))
        return np.sqrt(r2)

    def _base_process_var(self, means: np.ndarray) -> np.ndarray:
        """Unscaled per-frame process variances (N, 9) of the host (+ acceleration)."""
        if self.fixed_noise is not None:
            q = np.tile(self._fixed_q9, (means.shape[0], 1))
            if self.adaptive:
                q[:, 8] = (self._std_weight_acceleration * self._acc_scale(means)) ** 2
            return q
        if self._xyah:  # (the acceleration's h^2 coefficient is in _qc_h when adaptive)
            h2 = means[:, 3] * means[:, 3]
            q = h2[:, None] * self._qc_h
            q += self._qc_0
            return q
        w2 = means[:, 2] * means[:, 2]
        h2 = means[:, 3] * means[:, 3]
        q = w2[:, None] * self._qc_w
        q += h2[:, None] * self._qc_h
        if self.adaptive:
            r = self._acc_scale(means)
            q[:, 8] = (self._std_weight_acceleration * r) ** 2
        return q

    def _meas_var(self, means: np.ndarray, conf: np.ndarray | float) -> np.ndarray:
        """Diagonal of R (N, 4) at the (predicted) means, NSA-scaled by (1 - confidence)^2."""
        sx, sy = self._scales(means)
        sp = self._std_weight_position
        r = np.empty((means.shape[0], 4))
        if self.fixed_noise is not None:
            r[:] = self._fixed_r
        elif self._xyah:
            r[:, 0] = r[:, 1] = r[:, 3] = (sp * sy) ** 2
            r[:, 2] = _XYAH_MEAS_CONST**2
        else:
            r[:, 0] = r[:, 2] = (sp * sx) ** 2
            r[:, 1] = r[:, 3] = (sp * sy) ** 2
        f = (1.0 - np.asarray(conf, dtype=np.float64)) ** 2 * self._r_scale
        return r * (f[:, None] if np.ndim(f) == 1 else f)

    # ------------------------------------------------------------------ motion model f
    def _phi(self, dt: float) -> tuple[float, float, float]:
        lam = self.accel_decay_rate
        if lam * dt < 1e-8:
            return dt, 0.5 * dt * dt, 1.0
        e = math.exp(-lam * dt)
        phi1 = -math.expm1(-lam * dt) / lam
        phi2 = (dt - phi1) / lam
        return phi1, phi2, e


    @staticmethod
    def _unit(vx: np.ndarray, vy: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        inv = 1.0 / np.maximum(np.hypot(vx, vy), 1e-300)  # v = 0 -> u = 0
        return vx * inv, vy * inv

    def transition(self, points: np.ndarray, dt: float | None = None, heading: np.ndarray | None = None) -> np.ndarray:
        """The motion model f of the module docstring applied to points ``(..., 9)`` (vectorised)."""
        dt = 1.0 if dt is None else dt
        X = np.asarray(points, dtype=np.float64)
        Y = X.copy()
        Y[..., :4] += dt * X[..., 4:8]
        if not self.adaptive:
            return Y
        phi1, phi2, decay = self._phi(dt)
        acc = X[..., 8]
        at = np.where(np.abs(acc) > self.accel_threshold, acc, 0.0)
        if heading is None:
            ux, uy = self._unit(X[..., 4], X[..., 5])
        else:
            ux, uy = heading[..., 0], heading[..., 1]
        gx, gy = at * ux, at * uy  # acc * u
        Y[..., 0] += phi2 * gx
        Y[..., 1] += phi2 * gy
        Y[..., 4] += phi1 * gx
        Y[..., 5] += phi1 * gy
        Y[..., 8] = at * decay
        return Y

    def _dt_for_predict(self, dt: Any) -> float | None:
        dt = _validate_dt(dt)
        if dt is None and self._noise.seconds:
            raise ValueError("a filter configured in seconds (noise_config.time_unit='seconds') requires dt")
        return dt

    def _add_process_noise(self, P: np.ndarray, means: np.ndarray, dt: float | None) -> None:
        """P += Q (module docstring, 'Noise'), in place, without building the (N, 9, 9) Q."""
        q = self._base_process_var(means)
        d = self._diag9
        if dt is None:
            if P.flags.c_contiguous:
                P.reshape(P.shape[0], 81)[:, ::10] += q * self._q_disc  # the diagonals, as a strided view
            else:
                P[:, d, d] += q * self._q_disc
            return
        L = q * self._q_cont
        Lp, Lv = L[:, :4], L[:, 4:8]
        i4 = d[:4]
        P[:, i4, i4] += dt * Lp + (dt**3 / 3.0) * Lv
        P[:, i4 + 4, i4 + 4] += dt * Lv
        P[:, i4, i4 + 4] += (dt**2 / 2.0) * Lv
        P[:, i4 + 4, i4] += (dt**2 / 2.0) * Lv
        P[:, 8, 8] += dt * L[:, 8]

    def _heading(self, means: np.ndarray) -> np.ndarray:
        ux, uy = self._unit(means[:, 4], means[:, 5])
        return np.stack((ux, uy), axis=-1)

    def square_root(self, covs: np.ndarray) -> np.ndarray:
        """The matrix square root S (S S^T = P) that places the cubature points, batched (N, 9, 9).

        The lower Cholesky factor of P with the acceleration ordered *first*, permuted back: column 0 is
        ``P[:, 8] / sqrt(P[8, 8])`` and every other column has a zero acceleration entry, so only the two
        points ``x +- 3 S[:, 0]`` see a different acceleration. Any square root gives a valid third-degree
        spherical-radial rule (Arasaratnam & Haykin 2009); this one makes the rule closed-form for f (see
        :meth:`_predict_batch`).
        """
        perm = np.r_[8, 0:8]
        Lp = robust_cholesky(covs[:, perm][:, :, perm])
        Sq = np.empty_like(Lp)
        Sq[:, perm, :] = Lp
        return Sq

    def _predict_points(self, means: np.ndarray, covs: np.ndarray, dt: float | None) -> tuple[np.ndarray, np.ndarray]:
        """Eq. 4 evaluated literally: the 18 points ``x +- 3 S e_i`` through f, then mean / covariance + Q."""
        Sq = self.square_root(covs)
        offs = _SQRT9 * np.swapaxes(Sq, 1, 2)  # row i = 3 * column i of S
        pts = np.concatenate((means[:, None, :] + offs, means[:, None, :] - offs), axis=1)
        heading = self._heading(means)[:, None, :] if self.adaptive else None
        prop = self.transition(pts, dt, heading)
        m, P = cubature_transform(prop)
        self._add_process_noise(P, means, dt)
        return m, P

    def _motion_matrix(self, dt: float) -> tuple[np.ndarray, np.ndarray]:
        """A (9, 9) of :meth:`_predict_closed` and its (contiguous) transpose, cached per dt."""
        key = float(dt)
        hit = self._A_cache.get(key)
        if hit is None:
            A = np.eye(9)
            A[:4, 4:8] += dt * np.eye(4)
            if self.adaptive:
                A[8, 8] = 0.0  # the acceleration enters through b g(acc)
            hit = (A, np.ascontiguousarray(A.T))
            if len(self._A_cache) < 64:
                self._A_cache[key] = hit
        return hit

    def _predict_closed(self, means: np.ndarray, covs: np.ndarray, dt: float | None) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`_predict_closed_numpy`, computed by the compiled kernel ``kernels.predict_closed`` where it
        applies (numba installed; one frame, ``dt`` None)."""
        if _kernels.ENABLED and dt is None and means.dtype == np.float64 and covs.dtype == np.float64:
            phi1, phi2, decay = self._phi(1.0) if self.adaptive else (0.0, 0.0, 0.0)
            qd = _kernels.process_var_disc(means, self._xyah, self.adaptive, self.fixed_noise is not None, self._qc_h,
                                           self._qc_w, self._qc_0, self._fixed_q9, self._q_disc,
                                           self._std_weight_acceleration)
            return _kernels.predict_closed(np.ascontiguousarray(means), np.ascontiguousarray(covs), 1.0,
                                           bool(self.adaptive), phi1, phi2, decay, float(self.accel_threshold),
                                           qd, MIN_SIZE)
        return self._predict_closed_numpy(means, covs, dt)

    def _predict_closed_numpy(self, means: np.ndarray, covs: np.ndarray, dt: float | None,
                              ) -> tuple[np.ndarray, np.ndarray]:
        """Eq. 4 with the mean heading (or ``adaptive=False``) in closed form: the same 18 points, O(n^2).

        With the heading fixed, ``f(x) = A x + b g(acc)``: A the constant-velocity matrix (acceleration column
        and row zero), ``b = [phi2 u, 0, 0, phi1 u, 0, 0, e^(-lam dt)]`` and g Eq. 3's dead zone. With the
        square root of :meth:`square_root`, 16 points carry the mean acceleration and 2 carry
        ``acc +- 3 sigma_a``, so with ``g_+, g_-, g_0`` the dead zone at those values,
        ``m_g = (g_+ + g_- + 16 g_0) / 18``, ``V_g = ((g_+ - m_g)^2 + (g_- - m_g)^2 + 16 (g_0 - m_g)^2) / 18``,
        ``C = cov(x, g) = P[:, 8] (g_+ - g_-) / (6 sigma_a)``:
        mean ``A x + b m_g``, covariance ``A P A^T + A C b^T + b C^T A^T + V_g b b^T + Q``
        (identical to :meth:`_predict_points` up to rounding; the tests check it).
        """
        dt1 = 1.0 if dt is None else dt
        A, At = self._motion_matrix(dt1)
        AP = np.matmul(A, covs)
        P = np.matmul(AP, At)  # A P A^T (zero acceleration row / column when adaptive)
        m = means @ At
        if not self.adaptive:
            self._add_process_noise(P, means, dt)
            P = _sym(P)
            np.maximum(m[:, 2:4], MIN_SIZE, out=m[:, 2:4])
            return m, P
        # acceleration: A has a zero acceleration row / column
        APa = AP[:, :8, 8]  # A P[:, 8]: direction of A C = A Cov(x, g)
        phi1, phi2, decay = self._phi(dt1)
        v = means[:, 4:6]
        u = v / np.maximum(np.sqrt(v[:, 0] * v[:, 0] + v[:, 1] * v[:, 1]), 1e-300)[:, None]  # 0 when v = 0
        a = means[:, 8]
        paa = np.maximum(covs[:, 8, 8], 0.0)
        sa = np.sqrt(paa)
        tau = self.accel_threshold
        ap, am = a + _SQRT9 * sa, a - _SQRT9 * sa
        gp = ap * (np.abs(ap) > tau)
        gm = am * (np.abs(am) > tau)
        g0 = a * (np.abs(a) > tau)
        mg = (gp + gm + 16.0 * g0) * (1.0 / 18.0)
        vg = ((gp - mg) ** 2 + (gm - mg) ** 2 + 16.0 * (g0 - mg) ** 2) * (1.0 / 18.0)
        k = (gp - gm) / (2.0 * _SQRT9 * np.maximum(sa, 1e-300))  # sigma_a = 0 -> g_+ = g_- -> k = 0
        # b (N, 9) = [phi2 u, 0, 0, phi1 u, 0, 0, decay]: the heading part u @ B, then the decay entry
        B = np.zeros((2, 9))
        B[0, 0] = B[1, 1] = phi2
        B[0, 4] = B[1, 5] = phi1
        b = u @ B
        b[:, 8] = decay
        # A C b^T + b C^T A^T + V_g b b^T = w b^T + b w^T with w = A C + V_g b / 2
        w = 0.5 * vg[:, None] * b
        w[:, :8] += APa * k[:, None]
        wb = w[:, :, None] * b[:, None, :]
        P += wb
        P += np.swapaxes(wb, 1, 2)
        m += b * mg[:, None]
        self._add_process_noise(P, means, dt)
        P = _sym(P)
        np.maximum(m[:, 2:4], MIN_SIZE, out=m[:, 2:4])
        return m, P

    def _predict_batch(self, means: np.ndarray, covs: np.ndarray, dt: float | None) -> tuple[np.ndarray, np.ndarray]:
        """Eq. 3-4 for a batch (closed form where the model allows it, else the literal point set)."""
        if self._closed_form:
            return self._predict_closed(means, covs, dt)
        m, P = self._predict_points(means, covs, dt)
        np.maximum(m[:, 2:4], MIN_SIZE, out=m[:, 2:4])
        return m, P

    # ------------------------------------------------------------------ host API
    def initiate(self, measurement: Any) -> tuple[np.ndarray, np.ndarray]:
        """New track from a box ``(4,)``: mean = [z, 0 velocities, 0 acceleration], host P0 (+ acc)."""
        z = self._check_z(measurement)
        mean = np.zeros(9)
        mean[:4] = z
        np.maximum(mean[2:4], MIN_SIZE, out=mean[2:4])
        sp, sv = self._std_weight_position, self._std_weight_velocity
        if self.fixed_noise is not None:
            std = []
        elif self._xyah:
            h = z[3]
            std = [2 * sp * h, 2 * sp * h, _XYAH_POS_CONST, 2 * sp * h,
                   10 * sv * h, 10 * sv * h, _XYAH_VEL_CONST, 10 * sv * h]
        else:
            w, h = z[2], z[3]
            std = [2 * sp * w, 2 * sp * h, 2 * sp * w, 2 * sp * h,
                   10 * sv * w, 10 * sv * h, 10 * sv * w, 10 * sv * h]
        acc_std = ACC_INIT_FACTOR * self._std_weight_acceleration * float(self._acc_scale(mean[None])[0])
        if self.fixed_noise is not None:
            return mean, np.diag(np.append(self._fixed_p0, acc_std**2) * self._p0)
        var = np.square(np.array(std + [acc_std])) * self._p0
        return mean, np.diag(var)

    def predict(self, mean: Any, covariance: Any, *, dt: Any = None) -> tuple[np.ndarray, np.ndarray]:
        """One-track time update (Eq. 3-4); ``dt`` in the filter's time unit (default: one frame)."""
        mean, covariance = self._check_state(mean, covariance)
        dt = self._dt_for_predict(dt)
        m, P = self._predict_batch(mean[None], covariance[None], dt)
        return m[0], P[0]

    def multi_predict(self, mean: Any, covariance: Any, *, dt: Any = None) -> tuple[np.ndarray, np.ndarray]:
        """Batched time update of ``(N, 9)`` means and ``(N, 9, 9)`` covariances (Eq. 3-4)."""
        dt = self._dt_for_predict(dt)
        means, covs = self._check_states(mean, covariance)
        if means.shape[0] == 0:
            return means.copy(), covs.copy()
        return self._predict_batch(means, covs, dt)

    def multi_predict_own(self, mean: Any, covariance: Any, *, dt: Any = None) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`multi_predict` of states this filter produced (the adapters' batched predict of their tracks):
        the same result; shapes, finiteness and sizes are checked, positive definiteness is left to the checks of
        ``update`` and of the public methods (the filter's own predict and update keep it)."""
        dt = self._dt_for_predict(dt)
        means, covs = self._check_states(mean, covariance, pd=False)
        if means.shape[0] == 0:
            return means.copy(), covs.copy()
        return self._predict_batch(means, covs, dt)

    def project(self, mean: Any, covariance: Any, confidence: Any = 0.0) -> tuple[np.ndarray, np.ndarray]:
        """Measurement-space mean ``(4,)`` and innovation covariance ``H P H^T + R`` ``(4, 4)``."""
        mean, covariance = self._check_state(mean, covariance)
        c = self._check_confidence(confidence)
        r = self._meas_var(mean[None], c)[0]
        S = covariance[:4, :4].copy()
        S[range(4), range(4)] += r
        return mean[:4].copy(), S

    def update(self, mean: Any, covariance: Any, measurement: Any, confidence: Any = 0.0) -> tuple[np.ndarray, np.ndarray]:
        """One-track measurement update (Eq. 5-6; exact for the linear box measurement ``z = x[:4]``).

        This is the hosts' per-track hot path, so it is written with scalar noise terms and one solve of
        S = H P H^T + R (symmetric positive definite): the compiled ``kernels.kalman_update4`` (its own 4x4
        Cholesky factor, equal to LAPACK's result to ~1e-14 relative) where the kernels run, else one LAPACK
        ``dposv`` call; it computes the same ``K = P H^T S^-1``, ``x + K (z - H x)``, ``P - K S K^T`` as
        :meth:`multi_update`. For a filter with ``own_states`` (a patched tracker's) the input checks and R are
        part of the compiled call too (``kernels.kalman_update4_box``); an input it refuses takes the checked
        path, which names the problem.
        """
        mean = np.asarray(mean, dtype=np.float64)
        cov = np.asarray(covariance, dtype=np.float64)
        z = np.asarray(measurement, dtype=np.float64)
        if mean.shape != (9,) or cov.shape != (9, 9) or z.shape != (4,):
            self._check_state(mean, cov)
            self._check_z(z)
        box = _kernels.kalman_update4_box if _kernels.ENABLED else None
        if box is not None and self.own_states:
            # the patched trackers' hot path: checks, R and the update in one compiled call
            # (kernels.kalman_update4_box); an input it refuses (status 2) or an S it cannot factor (1) goes the
            # reference way below
            f = self._r_factor(confidence)
            status, new_mean, new_cov, _ = box(mean, cov, z, self._xyah, self.fixed_noise is not None, self._fixed_r,
                                               self._std_weight_position, f, _XYAH_MEAS_CONST**2, MIN_SIZE)
            if status == 0:
                return new_mean, new_cov
        ml, zl = mean.tolist(), z.tolist()
        w, h = ml[2], ml[3]
        if not (math.isfinite(sum(ml) + sum(zl) + cov.sum()) and w > 0 and h > 0 and zl[2] > 0 and zl[3] > 0):
            # slow path: name the problem (or, for values so large that the sum overflowed, proceed)
            mean, cov = self._check_state(mean, cov)
            z = self._check_z(z)
        elif not self.own_states:
            _check_pd1(cov)
        f = self._r_factor(confidence)
        sp = self._std_weight_position
        if self.fixed_noise is not None:  # the diagonal of R
            r = self._fixed_r * f
        elif self._xyah:
            rp = (sp * h) ** 2 * f
            r = np.array([rp, rp, _XYAH_MEAS_CONST**2 * f, rp])
        else:
            rw, rh = (sp * w) ** 2 * f, (sp * h) ** 2 * f
            r = np.array([rw, rh, rw, rh])
        kernel = _kernels.kalman_update4 if _kernels.ENABLED else None
        if kernel is not None:  # the same update by a compiled 4x4 Cholesky solve (equal to ~1e-14, not the bit)
            ok, new_mean, new_cov, _ = kernel(mean, cov, z, r, MIN_SIZE)
            if ok:
                return new_mean, new_cov
        S = cov[:4, :4].copy()
        S[_DIAG4, _DIAG4] += r
        y = z - mean[:4]
        _, Kt, info = _dposv(S, cov[:4, :], lower=1)  # Kt = S^-1 H P = K^T, (4, 9)
        if info != 0:
            Kt = _solve_spd(S, cov[:4, :])
        new_mean = mean + y @ Kt
        new_cov = cov - cov[:, :4] @ Kt
        new_cov += new_cov.T
        new_cov *= 0.5
        if new_mean[2] < MIN_SIZE:
            new_mean[2] = MIN_SIZE
        if new_mean[3] < MIN_SIZE:
            new_mean[3] = MIN_SIZE
        return new_mean, new_cov

    def multi_update(self, means: Any, covariances: Any, measurements: Any, confidence: Any = None) -> tuple[np.ndarray, np.ndarray]:
        """Batched :meth:`update`: ``(N, 9)``, ``(N, 9, 9)``, ``(N, 4)``; confidence None, scalar or ``(N,)``."""
        means, covs = self._check_states(means, covariances)
        n = means.shape[0]
        zs = self._check_zs(measurements, n)
        if confidence is None:
            conf: np.ndarray | float = 0.0
        else:
            conf = np.asarray(confidence, dtype=np.float64)
            if conf.ndim == 0:
                conf = float(conf)
            elif conf.shape != (n,):
                raise ValueError(f"confidence must be None, a scalar or shape ({n},); got {conf.shape}")
            if not np.all((np.asarray(conf) >= 0) & (np.asarray(conf) <= 1)):
                raise ValueError("confidence must lie in [0, 1]")
        if n == 0:
            return means.copy(), covs.copy()
        r = self._meas_var(means, conf)
        S = covs[:, :4, :4].copy()
        i4 = self._diag9[:4]
        S[:, i4, i4] += r
        PHt = covs[:, :, :4]
        ys = zs - means[:, :4]
        Kt = _solve_spd(S, np.swapaxes(PHt, 1, 2))  # (N, 4, 9)
        new_means = means + np.einsum("ni,nij->nj", ys, Kt)
        new_covs = _sym(covs - np.matmul(PHt, Kt))
        np.maximum(new_means[:, 2:4], MIN_SIZE, out=new_means[:, 2:4])
        return new_means, new_covs

    def update_position(self, means: Any, covariances: Any, centres: Any, noise_scale: Any = 1.0) -> tuple[np.ndarray, np.ndarray]:
        """Batched pseudo-measurement of the box centre (x, y) only (used by GMCS / STMP).

        R = noise_scale^2 * the host's position R for x and y ((sigma_p h)^2 twice for xyah, (sigma_p w)^2 and
        (sigma_p h)^2 for xywh; times ``noise_config.measurement_noise_scale``), evaluated at the predicted mean.
        """
        means, covs = self._check_states(means, covariances)
        return self._update_position(means, covs, centres, noise_scale)

    def update_position_own(self, means: Any, covariances: Any, centres: Any, noise_scale: Any = 1.0,
                            ) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`update_position` of states this filter produced (the handler's low tracks): the same result;
        shapes, finiteness and sizes are checked, positive definiteness is not re-checked (as
        :meth:`multi_predict_own`). The centres and noise scales are checked as there."""
        kernel = _kernels.update_position_checked if _kernels.ENABLED else None
        if (kernel is not None and type(means) is np.ndarray and means.dtype == np.float64 and means.ndim == 2
                and means.shape[1] == 9 and type(covariances) is np.ndarray and covariances.dtype == np.float64
                and covariances.shape == (means.shape[0], 9, 9) and type(centres) is np.ndarray
                and centres.dtype == np.float64 and centres.shape == (means.shape[0], 2)):
            n = means.shape[0]
            ns = np.asarray(noise_scale, dtype=np.float64)
            if ns.ndim == 0:
                ns = np.full(n, float(ns))
            if ns.shape == (n,) and n:
                # the variances of _meas_var at confidence 0: f = (1 - 0)^2 * _r_scale, as there
                f = (1.0 - np.float64(0.0)) ** 2 * self._r_scale
                fixed = self._fixed_r[:2] if self.fixed_noise is not None else _NO_FIXED_R
                ok, m, P = kernel(np.ascontiguousarray(means), np.ascontiguousarray(covariances),
                                  np.ascontiguousarray(centres), ns, self._xyah, float(self._std_weight_position),
                                  float(f), np.ascontiguousarray(fixed, dtype=np.float64), MIN_SIZE)
                if ok:
                    return m, P
        means, covs = self._check_states(means, covariances, pd=False)  # raises what the kernel refused
        return self._update_position(means, covs, centres, noise_scale)

    def _update_position(self, means: np.ndarray, covs: np.ndarray, centres: Any, noise_scale: Any,
                         ) -> tuple[np.ndarray, np.ndarray]:
        n = means.shape[0]
        c = np.asarray(centres, dtype=np.float64)
        if c.shape != (n, 2):
            raise ValueError(f"centres must have shape ({n}, 2); got {c.shape}")
        if not np.isfinite(c).all():
            raise ValueError("centres contain NaN or inf")
        ns = np.asarray(noise_scale, dtype=np.float64)
        if ns.ndim == 0:
            ns = np.full(n, float(ns))
        if ns.shape != (n,):
            raise ValueError(f"noise_scale must be a scalar or shape ({n},); got {ns.shape}")
        if not (np.isfinite(ns).all() and (ns > 0).all()):
            raise ValueError("noise_scale must be finite and > 0")
        if n == 0:
            return means.copy(), covs.copy()
        r = self._meas_var(means, 0.0)[:, :2] * (ns * ns)[:, None]
        if _kernels.ENABLED:  # the same arithmetic, compiled
            return _kernels.update_position(np.ascontiguousarray(means), np.ascontiguousarray(covs), c, r, MIN_SIZE)
        return self._update_position_numpy(means, covs, c, r)

    @staticmethod
    def _update_position_numpy(means: np.ndarray, covs: np.ndarray, c: np.ndarray, r: np.ndarray,
                               ) -> tuple[np.ndarray, np.ndarray]:
        """The position update of :meth:`_update_position` on checked input (``r`` (N, 2) the x / y measurement
        variances), in NumPy: the reference of ``kernels.update_position``."""
        n = means.shape[0]
        s00 = covs[:, 0, 0] + r[:, 0]
        s11 = covs[:, 1, 1] + r[:, 1]
        s01 = 0.5 * (covs[:, 0, 1] + covs[:, 1, 0])
        det = s00 * s11 - s01 * s01
        inv = np.empty((n, 2, 2))
        inv[:, 0, 0] = s11 / det
        inv[:, 1, 1] = s00 / det
        inv[:, 0, 1] = inv[:, 1, 0] = -s01 / det
        # the 2-term products written out (not BLAS / einsum products, whose rounding depends on the shape and the
        # machine's kernels): the compiled kernels.update_position computes the same values to the bit
        h0, h1 = covs[:, 0, :], covs[:, 1, :]  # H P, rows (N, 9)
        k0 = inv[:, 0, 0, None] * h0 + inv[:, 0, 1, None] * h1  # K^T, rows (N, 9)
        k1 = inv[:, 1, 0, None] * h0 + inv[:, 1, 1, None] * h1
        e = c - means[:, :2]
        new_means = means + (e[:, 0, None] * k0 + e[:, 1, None] * k1)
        new_covs = _sym(covs - (h0[:, :, None] * k0[:, None, :] + h1[:, :, None] * k1[:, None, :]))
        np.maximum(new_means[:, 2:4], MIN_SIZE, out=new_means[:, 2:4])
        return new_means, new_covs

    def gating_distance(
        self,
        mean: Any,
        covariance: Any,
        measurements: Any,
        only_position: bool = False,
        metric: str = "maha",
    ) -> np.ndarray:
        """Squared Mahalanobis (``"maha"``) or squared Euclidean (``"gaussian"``) distance ``(M,)``."""
        if metric not in ("maha", "gaussian"):
            raise ValueError(f"invalid distance metric {metric!r}; use 'maha' or 'gaussian'")
        z, S = self.project(mean, covariance)
        meas = np.asarray(measurements, dtype=np.float64)
        if meas.ndim == 1:
            meas = meas[None]
        if meas.ndim != 2 or meas.shape[1] != 4:
            raise ValueError(f"measurements must have shape (M, 4); got {np.shape(measurements)}")
        if not np.isfinite(meas).all():
            raise ValueError("measurements contain NaN or inf")
        if only_position:
            z, S, meas = z[:2], S[:2, :2], meas[:, :2]
        d = meas - z
        if metric == "gaussian":
            return np.sum(d * d, axis=1)
        L = robust_cholesky(S)
        y = np.linalg.solve(L, d.T)  # (LAPACK gesv; scipy's solve_triangular stalls under a loaded BLAS pool)
        return np.sum(y * y, axis=0)


def _not_pd(covs: np.ndarray, name: str) -> ValueError | None:
    """Why the (N, n, n) finite ``covs`` are not accepted as covariances (see ``PD_SYMMETRY_TOL`` and
    ``PD_EIGEN_TOL``), as a ``ValueError`` naming the first offending matrix; None when they all are."""
    d = np.diagonal(covs, axis1=1, axis2=2)
    for i in np.flatnonzero(~(d > 0).all(axis=1))[:1]:
        return ValueError(f"{name} [{i}] is not positive definite: variance(s) <= 0 on its diagonal {d[i].tolist()}")
    top = d.max(axis=1)
    asym = np.abs(covs - np.swapaxes(covs, 1, 2)).max(axis=(1, 2))
    for i in np.flatnonzero(asym > PD_SYMMETRY_TOL * top)[:1]:
        return ValueError(f"{name} [{i}] is not symmetric: |P - P^T| reaches {asym[i]:.3g} with variances up to "
                          f"{top[i]:.3g}")
    try:
        np.linalg.cholesky(covs)
        return None
    except np.linalg.LinAlgError:
        pass
    w = np.linalg.eigvalsh(covs)
    for i in np.flatnonzero(w[:, 0] < -PD_EIGEN_TOL * np.abs(w).max(axis=1))[:1]:
        return ValueError(f"{name} [{i}] is not positive definite: smallest eigenvalue {w[i, 0]:.3g}, largest "
                          f"{w[i, -1]:.3g}")
    return None


def _check_pd(covs: np.ndarray, name: str = "covariance") -> None:
    """``ValueError`` unless every finite (N, n, n) covariance is symmetric and positive definite (module
    constants ``PD_SYMMETRY_TOL``, ``PD_EIGEN_TOL``). One batched Cholesky on the fast path."""
    n = covs.shape[0]
    if n == 0:
        return
    try:
        np.linalg.cholesky(covs)  # reads the lower triangles only; then the symmetry of the whole batch at once
        # (P - P^T is antisymmetric, so its max is its max |.|; a positive-definite matrix's largest entry is a
        # variance)
        if (covs - np.swapaxes(covs, 1, 2)).max() <= PD_SYMMETRY_TOL * covs.max(axis=(1, 2)).min():
            return
    except np.linalg.LinAlgError:
        pass
    err = _not_pd(covs, name)
    if err is not None:
        raise err


def _check_pd1(cov: np.ndarray, name: str = "covariance") -> None:
    """:func:`_check_pd` for one finite (n, n) covariance (one LAPACK ``dpotrf`` on the fast path)."""
    _, info = _dpotrf(cov, lower=1, clean=0, overwrite_a=0)
    if info == 0 and (cov - cov.T).max() <= PD_SYMMETRY_TOL * cov.max():  # (as in _check_pd)
        return
    err = _not_pd(cov[None], name)
    if err is not None:
        raise ValueError(str(err).replace(f"{name} [0]", name, 1))


def _check_fixed_noise(fixed: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(initial (8,), process (8,), measurement (4,))`` finite positive variances, as float arrays."""
    try:
        p0, q, r = (np.asarray(x, dtype=np.float64) for x in fixed)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"fixed_noise must be (initial (8,), process (8,), measurement (4,)) variances: {exc}") from exc
    for name, x, n in (("initial", p0, 8), ("process", q, 8), ("measurement", r, 4)):
        if x.shape != (n,) or not np.isfinite(x).all() or not (x > 0).all():
            raise ValueError(f"fixed_noise {name} must be {n} finite variances > 0; got {x!r}")
    return p0, q, r


def _solve_spd(S: np.ndarray, B: np.ndarray) -> np.ndarray:
    """S^-1 B for (4,4)/(N,4,4) symmetric positive-definite S (LU solve; S = H P H^T + R with R > 0)."""
    try:
        return np.linalg.solve(S, B)
    except np.linalg.LinAlgError:
        L = robust_cholesky(S)
        Lt = np.swapaxes(L, -1, -2)
        return np.linalg.solve(Lt, np.linalg.solve(L, B))
