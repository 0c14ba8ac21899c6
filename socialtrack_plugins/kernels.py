"""Compiled per-frame kernels (optional: ``pip install socialtrack-plugins[fast]`` brings numba).

The per-frame work of the plug-ins is done on small arrays (tens of tracks), where NumPy's cost is the fixed
overhead of each call, not the arithmetic. Each function here is one compiled loop that computes the same values
as a NumPy reference, which stays in its module as the specification and the fallback:

* :func:`predict_closed`: VACKF's closed-form time update for one frame with the cubature moments of the dead
  zone (reference ``VACKF._predict_closed_numpy``), and :func:`process_var_disc`, its process variances
  (``VACKF._base_process_var`` times the per-frame scales);
* :func:`kalman_update4_box`: the input checks and measurement variances of ``VACKF.update`` around
  :func:`kalman_update4` in one call;
* :func:`boxes_valid`: whether every detection row passes ``adapters._common.valid_detection_mask``;
* :func:`update_position`: the position-only pseudo-update of GMCS / STMP (``VACKF._update_position_numpy``), and
  :func:`update_position_checked`, the same with the input checks and measurement variances of
  ``VACKF.update_position_own`` in one call;
* :func:`gmcs_compensate`: Eq. 7-9 (the NumPy body of ``social.gmcs.compensate``);
* :func:`translation_round`: one round of the frame shift's translation, i.e. the mutual-best-IoU pairs and the
  medians of their offsets (the NumPy round of ``social.frame_shift.frame_shift``; the gates stay in Python);
* :func:`history_at`, :func:`history_window`, :func:`history_observed_run`, :func:`history_missed`,
  :func:`history_warp`, :func:`history_write`, :func:`history_slots`, :func:`history_record_held`: the ring-buffer
  reads, the camera-motion warp, the per-frame write and the id lookup of ``social.history.TrackHistory``;
* :func:`handler_select`: the selection part of ``LowQualityHandler.step`` (which low tracks get a GMCS centre,
  which go to STMP with which window) in one call, for the configurations its docstring names; it calls the GMCS
  and history kernels above, so it is equal to the bit too;
* :func:`stmp_forward`: STMP's cascade LSTM (``social.stmp.STMP._predict_normalised_numpy``), and
  :func:`stmp_centres`, the whole pixel prediction around it (``STMP._predict_screened``): the kernels that are
  **not** equal to the bit (see below).

The kernels do the reference's floating-point operations in the reference's order (numpy's pairwise summation
included, :func:`_pairwise_sum`), so the results are equal to the bit; ``tests/test_kernels.py`` checks each with
``np.array_equal`` and the tracking output end to end. Five cannot be, because their references' order of
summation is a library's:

* :func:`stmp_forward` and :func:`stmp_centres`: the reference multiplies float32 matrices with the BLAS and takes
  NumPy's float32 ``tanh``; the kernels multiply with the same BLAS but compute ``tanh`` themselves
  (:func:`_tanh_into`, within 2e-7 of the exact value where NumPy's float32 ``tanh`` is within 6e-8). The
  predictions agree with the reference to about 1e-7 box heights;
* :func:`camera_motion9`: the reference's ``T P T^T`` is a BLAS product; the kernel uses T's 2x2 block structure
  (within ~1e-16 relative);
* :func:`kalman_update4` (and :func:`kalman_update4_box`, which calls it): the reference solves with LAPACK's
  ``dposv``; the kernel by its own 4x4 Cholesky factor (within ~1e-14 relative).

Their tests bound the difference and check the tracking output with them against the output without them (the
same frames, ids and scores, boxes within 1e-3 px); ``benchmarks/kernels_same_metrics.py`` checks that the MOT17
val ablation reads the same to the digit with the kernels on and off. ``ENABLED`` is True when numba imports and the environment
variable ``SOCIALTRACK_KERNELS`` is not ``0``; otherwise the callers run their NumPy reference. numba caches the
compiled code on disk (``cache=True``): the first process on a machine compiles (about 25 s), later ones load it.
"""
from __future__ import annotations

import math
import os

import numpy as np

__all__ = ["ENABLED", "boxes_valid", "camera_motion9", "describe", "gmcs_compensate", "handler_select", "history_at",
           "history_missed", "history_observed_run", "history_record_held", "history_slots", "history_warp",
           "history_window", "history_write", "kalman_update4", "kalman_update4_box", "predict_closed",
           "process_var_disc", "stmp_centres", "stmp_forward", "translation_round", "update_position",
           "update_position_checked"]

try:  # numba is optional
    if os.environ.get("SOCIALTRACK_KERNELS", "1") == "0":
        raise ImportError("disabled by SOCIALTRACK_KERNELS=0")
    from numba import njit
except ImportError:
    ENABLED = False
    predict_closed = None
    translation_round = None
    gmcs_compensate = None
    update_position = None
    history_at = history_window = history_observed_run = history_missed = history_warp = history_write = None
    stmp_forward = stmp_centres = handler_select = history_slots = update_position_checked = None
    history_record_held = camera_motion9 = kalman_update4 = None
    kalman_update4_box = process_var_disc = boxes_valid = None
else:
    ENABLED = True

    @njit(cache=True, nogil=True)
    def predict_closed(means, covs, dt, adaptive, phi1, phi2, decay, tau, qd, min_size):  # pragma: no cover
        """One time update of (N, 9) means and (N, 9, 9) covariances; ``qd`` (N, 9) the process variances
        added to the diagonal. Returns new (means, covariances)."""
        n = means.shape[0]
        m_out = np.empty((n, 9))
        p_out = np.empty((n, 9, 9))
        AP = np.empty((9, 9))
        P = np.empty((9, 9))
        b = np.zeros(9)
        w = np.empty(9)
        for t in range(n):
            x = means[t]
            C = covs[t]
            # A P: rows 0-3 get dt times rows 4-7; row 8 is zero when adaptive (A[8, 8] = 0)
            for i in range(9):
                for j in range(9):
                    if i < 4:
                        AP[i, j] = C[i, j] + dt * C[i + 4, j]
                    elif i < 8 or not adaptive:
                        AP[i, j] = C[i, j]
                    else:
                        AP[i, j] = 0.0
            # (A P) A^T: columns likewise
            for i in range(9):
                for j in range(9):
                    if j < 4:
                        P[i, j] = AP[i, j] + dt * AP[i, j + 4]
                    elif j < 8 or not adaptive:
                        P[i, j] = AP[i, j]
                    else:
                        P[i, j] = 0.0
            m = m_out[t]
            for i in range(9):
                if i < 4:
                    m[i] = x[i] + dt * x[i + 4]
                elif i < 8 or not adaptive:
                    m[i] = x[i]
                else:
                    m[i] = 0.0
            if adaptive:
                vx, vy = x[4], x[5]
                nrm = max(math.sqrt(vx * vx + vy * vy), 1e-300)
                ux, uy = vx / nrm, vy / nrm
                a = x[8]
                sa = math.sqrt(max(C[8, 8], 0.0))
                ap, am = a + 3.0 * sa, a - 3.0 * sa
                gp = ap if abs(ap) > tau else 0.0
                gm = am if abs(am) > tau else 0.0
                g0 = a if abs(a) > tau else 0.0
                mg = (gp + gm + 16.0 * g0) * (1.0 / 18.0)
                vg = ((gp - mg) ** 2 + (gm - mg) ** 2 + 16.0 * (g0 - mg) ** 2) * (1.0 / 18.0)
                k = (gp - gm) / (2.0 * 3.0 * max(sa, 1e-300))
                b[0] = ux * phi2
                b[1] = uy * phi2
                b[4] = ux * phi1
                b[5] = uy * phi1
                b[8] = decay
                for i in range(9):
                    w[i] = 0.5 * vg * b[i]
                for i in range(8):
                    w[i] += AP[i, 8] * k
                for i in range(9):
                    for j in range(9):
                        P[i, j] += w[i] * b[j]
                for i in range(9):
                    for j in range(9):
                        P[i, j] += w[j] * b[i]
                for i in range(9):
                    m[i] += b[i] * mg
            for i in range(9):
                P[i, i] += qd[t, i]
            Po = p_out[t]
            for i in range(9):
                for j in range(9):
                    Po[i, j] = 0.5 * (P[i, j] + P[j, i])
            if m[2] < min_size:
                m[2] = min_size
            if m[3] < min_size:
                m[3] = min_size
        return m_out, p_out

    @njit(cache=True, nogil=True)
    def _median_sorted(s):  # pragma: no cover
        p = s.shape[0]
        if p % 2:
            return s[p // 2]
        return (s[p // 2 - 1] + s[p // 2]) / 2.0

    @njit(cache=True, nogil=True)
    def translation_round(trk, det, tx, ty, min_iou):  # pragma: no cover
        """One round of the frame shift's translation on checked, non-empty (N, 4) / (M, 4) xyxy boxes, the
        tracks moved by (tx, ty): the mutual-best-IoU pairs with IoU >= ``min_iou``, their offsets
        ``e = c(detection) - c(moved box)``, and the per-axis medians of ``e`` and of ``|e - median|``.
        Returns (pairs, mx, my, ax, ay); the medians are NaN without pairs."""
        n, nd = trk.shape[0], det.shape[0]
        iou = np.empty((n, nd))
        for i in range(n):
            x1 = trk[i, 0] + tx
            y1 = trk[i, 1] + ty
            x2 = trk[i, 2] + tx
            y2 = trk[i, 3] + ty
            area = (x2 - x1) * (y2 - y1)
            for j in range(nd):
                iw = max(min(x2, det[j, 2]) - max(x1, det[j, 0]), 0.0)
                ih = max(min(y2, det[j, 3]) - max(y1, det[j, 1]), 0.0)
                inter = iw * ih
                union = max(area + (det[j, 2] - det[j, 0]) * (det[j, 3] - det[j, 1]) - inter, 1e-300)
                iou[i, j] = inter / union
        best_det = np.empty(n, np.int64)
        best_trk = np.empty(nd, np.int64)
        for i in range(n):  # argmax: the first maximum, as numpy's
            bj = 0
            for j in range(1, nd):
                if iou[i, j] > iou[i, bj]:
                    bj = j
            best_det[i] = bj
        for j in range(nd):
            bi = 0
            for i in range(1, n):
                if iou[i, j] > iou[bi, j]:
                    bi = i
            best_trk[j] = bi
        ex = np.empty(n)
        ey = np.empty(n)
        pairs = 0
        for i in range(n):
            j = best_det[i]
            if best_trk[j] == i and iou[i, j] >= min_iou:
                ex[pairs] = 0.5 * (det[j, 0] + det[j, 2]) - 0.5 * ((trk[i, 0] + tx) + (trk[i, 2] + tx))
                ey[pairs] = 0.5 * (det[j, 1] + det[j, 3]) - 0.5 * ((trk[i, 1] + ty) + (trk[i, 3] + ty))
                pairs += 1
        if pairs == 0:
            return 0, np.nan, np.nan, np.nan, np.nan
        mx = _median_sorted(np.sort(ex[:pairs]))
        my = _median_sorted(np.sort(ey[:pairs]))
        ax = _median_sorted(np.sort(np.abs(ex[:pairs] - mx)))
        ay = _median_sorted(np.sort(np.abs(ey[:pairs] - my)))
        return pairs, mx, my, ax, ay

    @njit(cache=True, nogil=True)
    def _pairwise_block(a, lo, n):  # pragma: no cover
        """numpy's pairwise summation of ``a[lo : lo + n]`` for n <= 128: sequential below 8 terms, else eight
        interleaved partial sums combined as a tree, then the remainder."""
        if n < 8:
            res = 0.0
            for i in range(n):
                res += a[lo + i]
            return res
        r = np.empty(8)
        for j in range(8):
            r[j] = a[lo + j]
        i = 8
        while i < n - (n % 8):
            for j in range(8):
                r[j] += a[lo + i + j]
            i += 8
        res = ((r[0] + r[1]) + (r[2] + r[3])) + ((r[4] + r[5]) + (r[6] + r[7]))
        while i < n:
            res += a[lo + i]
            i += 1
        return res

    @njit(cache=True, nogil=True)
    def _pairwise_sum(a, lo, n):  # pragma: no cover
        """Sum of ``a[lo : lo + n]`` in the order of numpy's pairwise summation (``np.add.reduce`` over a
        contiguous axis): blocks of at most 128 (:func:`_pairwise_block`), larger ranges split in two halves (the
        first a multiple of 8) and the halves' sums added. The split tree is walked with an explicit stack
        (numba's on-disk cache does not keep recursive functions)."""
        if n <= 128:
            return _pairwise_block(a, lo, n)
        los = np.empty(128, np.int64)
        ns = np.empty(128, np.int64)
        state = np.zeros(128, np.int64)
        vals = np.empty(128)
        top, nv = 1, 0
        los[0], ns[0] = lo, n
        while top > 0:
            t = top - 1
            if ns[t] <= 128:
                vals[nv] = _pairwise_block(a, los[t], ns[t])
                nv += 1
                top -= 1
            elif state[t] == 0:  # push the right half, then the left one (evaluated first)
                state[t] = 1
                n2 = ns[t] // 2
                n2 -= n2 % 8
                los[top], ns[top], state[top] = los[t] + n2, ns[t] - n2, 0
                los[top + 1], ns[top + 1], state[top + 1] = los[t], n2, 0
                top += 2
            else:  # both halves done: left + right
                vals[nv - 2] = vals[nv - 2] + vals[nv - 1]
                nv -= 1
                top -= 1
        return vals[0]

    @njit(cache=True, nogil=True)
    def gmcs_compensate(low_pos, low_vel, low_width, low_prev_pos, low_prev_vel, high_pos, high_vel, high_prev_vel,
                        threshold, min_speed, min_distance):  # pragma: no cover
        """Eq. 7-9 on checked input with N >= 1 low and M >= 1 high tracks (``social.gmcs.compensate``).
        Returns (centres (N, 2), has_neighbour (N,), similarity (N, M), neighbours (N, M))."""
        n, m = low_pos.shape[0], high_pos.shape[0]
        s = np.empty((n, m))
        nb = np.zeros((n, m), np.bool_)
        has = np.zeros(n, np.bool_)
        centres = np.full((n, 2), np.nan)
        hn = np.empty(m)
        hs = np.empty(m, np.bool_)
        wrow = np.empty(m)
        for j in range(m):
            hx, hy = high_vel[j, 0], high_vel[j, 1]
            hn[j] = math.sqrt(hx * hx + hy * hy)
            hs[j] = hn[j] < min_speed or hn[j] == 0
        for i in range(n):
            lx, ly = low_vel[i, 0], low_vel[i, 1]
            ln = math.sqrt(lx * lx + ly * ly)
            ls = ln < min_speed or ln == 0
            for j in range(m):
                dx = low_pos[i, 0] - high_pos[j, 0]
                dy = low_pos[i, 1] - high_pos[j, 1]
                d = max(math.sqrt(dx * dx + dy * dy) / low_width[i], min_distance)
                if ls and hs[j]:
                    cos = 1.0
                elif ls or hs[j]:
                    cos = 0.0
                else:
                    cos = (lx * high_vel[j, 0] + ly * high_vel[j, 1]) / (ln * hn[j])
                    cos = min(max(cos, -1.0), 1.0)
                v = 2.0 - cos
                if v >= 2.0:
                    s[i, j] = -np.inf
                else:
                    s[i, j] = 1.0 / (d * v)
                if s[i, j] > threshold:
                    nb[i, j] = True
                    has[i] = True
            if has[i]:
                # numpy's orders: the weighted centres summed in sequence over the neighbours, the weights by
                # numpy's pairwise summation over the whole row (zeros for non-neighbours)
                cx = cy = 0.0
                for j in range(m):
                    if nb[i, j]:
                        w = s[i, j]
                        wrow[j] = w
                        cx += w * (low_prev_pos[i, 0] + (low_prev_vel[i, 0] - high_prev_vel[j, 0]) + high_vel[j, 0])
                        cy += w * (low_prev_pos[i, 1] + (low_prev_vel[i, 1] - high_prev_vel[j, 1]) + high_vel[j, 1])
                    else:
                        wrow[j] = 0.0
                wsum = _pairwise_sum(wrow, 0, m)
                centres[i, 0] = cx / wsum
                centres[i, 1] = cy / wsum
        return centres, has, s, nb

    @njit(cache=True, nogil=True)
    def update_position(means, covs, centres, r, min_size):  # pragma: no cover
        """Kalman update of (N, 9) means / (N, 9, 9) covariances with the centre (x, y) measured as ``centres``
        (N, 2), measurement variances ``r`` (N, 2) (``VACKF._update_position``). Returns (means, covariances)."""
        n = means.shape[0]
        m_out = np.empty((n, 9))
        p_out = np.empty((n, 9, 9))
        Kt = np.empty((2, 9))
        P = np.empty((9, 9))
        for t in range(n):
            C = covs[t]
            s00 = C[0, 0] + r[t, 0]
            s11 = C[1, 1] + r[t, 1]
            s01 = 0.5 * (C[0, 1] + C[1, 0])
            det = s00 * s11 - s01 * s01
            i00, i11, i01 = s11 / det, s00 / det, -s01 / det
            for j in range(9):
                Kt[0, j] = i00 * C[0, j] + i01 * C[1, j]
                Kt[1, j] = i01 * C[0, j] + i11 * C[1, j]
            e0 = centres[t, 0] - means[t, 0]
            e1 = centres[t, 1] - means[t, 1]
            for j in range(9):
                m_out[t, j] = means[t, j] + (e0 * Kt[0, j] + e1 * Kt[1, j])
            for i in range(9):
                for j in range(9):
                    P[i, j] = C[i, j] - (C[0, i] * Kt[0, j] + C[1, i] * Kt[1, j])
            for i in range(9):
                for j in range(9):
                    p_out[t, i, j] = 0.5 * (P[i, j] + P[j, i])
            if m_out[t, 2] < min_size:
                m_out[t, 2] = min_size
            if m_out[t, 3] < min_size:
                m_out[t, 3] = min_size
        return m_out, p_out

    @njit(cache=True, nogil=True)
    def history_at(frames, data, observed, slots, frame, capacity):  # pragma: no cover
        """``TrackHistory.at`` gathered from the ring buffer: (entries (N, 6), NaN where none; observed (N,);
        valid (N,)) of ``slots`` (-1: unknown id) at ``frame``."""
        n = slots.shape[0]
        e = np.empty((n, 6))
        obs = np.zeros(n, np.bool_)
        valid = np.zeros(n, np.bool_)
        pos = frame % capacity
        for i in range(n):
            s = slots[i]
            if s >= 0 and frames[s, pos] == frame:
                valid[i] = True
                obs[i] = observed[s, pos]
                for k in range(6):
                    e[i, k] = data[s, pos, k]
            else:
                for k in range(6):
                    e[i, k] = np.nan
        return e, obs, valid

    @njit(cache=True, nogil=True)
    def history_window(frames, data, observed, slots, frame, length, capacity):  # pragma: no cover
        """``TrackHistory.window``: (entries (N, L, 6), NaN where none; observed (N, L); present (N, L);
        complete (N,)) of ``slots`` at frames ``frame - L .. frame - 1``."""
        n = slots.shape[0]
        e = np.empty((n, length, 6))
        obs = np.zeros((n, length), np.bool_)
        present = np.zeros((n, length), np.bool_)
        complete = np.ones(n, np.bool_)
        for i in range(n):
            s = slots[i]
            for t in range(length):
                want = frame - length + t
                pos = want % capacity
                if s >= 0 and frames[s, pos] == want:
                    present[i, t] = True
                    obs[i, t] = observed[s, pos]
                    for k in range(6):
                        e[i, t, k] = data[s, pos, k]
                else:
                    complete[i] = False
                    for k in range(6):
                        e[i, t, k] = np.nan
        return e, obs, present, complete

    @njit(cache=True, nogil=True)
    def history_observed_run(slots, frame, run, last_frame, last_observed, segment_start, never):  # pragma: no cover
        """``TrackHistory.observed_run`` of ``slots`` (N,) (-1: unknown id)."""
        n = slots.shape[0]
        out = np.zeros(n, np.int64)
        for i in range(n):
            s = slots[i]
            if s < 0:
                continue
            r = run[s]
            lo = last_observed[s]
            if last_frame[s] == frame - 1 and lo != never and lo - r + 1 >= segment_start[s]:
                out[i] = r
        return out

    @njit(cache=True, nogil=True)
    def history_missed(slots, frame, last_observed, never):  # pragma: no cover
        """``TrackHistory.missed`` of ``slots`` (N,) (-1: unknown id): frames since the last observation, ``-never``
        for tracks never observed or unknown."""
        n = slots.shape[0]
        out = np.empty(n, np.int64)
        for i in range(n):
            last = last_observed[slots[i]] if slots[i] >= 0 else never
            out[i] = -never if last == never else frame - last
        return out

    @njit(cache=True, nogil=True)
    def history_warp(data, used, A, t):  # pragma: no cover
        """``TrackHistory.apply_camera_motion`` in place on the ring buffer ``data`` (S, capacity, 6): in every
        used slot, centres ``c -> A c + t`` and velocities ``v -> A v`` (A (2, 2), t (2,))."""
        a00, a01, a10, a11 = A[0, 0], A[0, 1], A[1, 0], A[1, 1]
        for s in range(data.shape[0]):
            if not used[s]:
                continue
            for k in range(data.shape[1]):
                x, y = data[s, k, 0], data[s, k, 1]
                data[s, k, 0] = (x * a00 + y * a01) + t[0]
                data[s, k, 1] = (x * a10 + y * a11) + t[1]
                x, y = data[s, k, 4], data[s, k, 5]
                data[s, k, 4] = x * a00 + y * a01
                data[s, k, 5] = x * a10 + y * a11


    @njit(cache=True, nogil=True)
    def history_write(slots, frame, values, observed, frames, data, obs_ring, last_frame, last_observed, run,
                      segment_start, capacity):  # pragma: no cover
        """The per-frame write of ``TrackHistory._record_rows`` for held, distinct ``slots`` (N,): each slot's
        segment start, observed run, last observed / last recorded frame, and its ring entry at ``frame``
        (``values`` (N, 6), ``observed`` (N,))."""
        pos = frame % capacity
        for i in range(slots.shape[0]):
            s = slots[i]
            contiguous = last_frame[s] == frame - 1
            if not contiguous:
                segment_start[s] = frame
            if observed[i]:
                run[s] = run[s] + 1 if contiguous and last_observed[s] == frame - 1 else 1
                last_observed[s] = frame
            last_frame[s] = frame
            frames[s, pos] = frame
            for k in range(6):
                data[s, pos, k] = values[i, k]
            obs_ring[s, pos] = observed[i]

    @njit(cache=True, nogil=True)
    def update_position_checked(means, covs, centres, scales, xyah, sp, f, fixed_r, min_size):  # pragma: no cover
        """``VACKF.update_position_own`` in one call: the checks (finite means, covariances and centres, sizes > 0,
        noise scales finite and > 0), the centre variances of ``VACKF._meas_var`` (``(sp * h)^2`` per axis, or
        ``fixed_r`` (2,) where it is not empty, times ``f``, times the squared scale: the same operations) and
        :func:`update_position`. ``scales`` (N,). Returns (ok, means, covariances); not ok: nothing was
        computed (the NumPy path raises the error)."""
        n = means.shape[0]
        r = np.empty((n, 2))
        for t in range(n):
            if not (math.isfinite(centres[t, 0]) and math.isfinite(centres[t, 1])):
                return False, means, covs
            ns = scales[t]
            if not (math.isfinite(ns) and ns > 0):
                return False, means, covs
            for k in range(9):
                if not math.isfinite(means[t, k]):
                    return False, means, covs
                for j in range(9):
                    if not math.isfinite(covs[t, k, j]):
                        return False, means, covs
            if not (means[t, 2] > 0 and means[t, 3] > 0):
                return False, means, covs
            ns2 = ns * ns
            if fixed_r.shape[0]:
                r[t, 0] = (fixed_r[0] * f) * ns2
                r[t, 1] = (fixed_r[1] * f) * ns2
            else:
                vy = sp * means[t, 3]
                vy = vy * vy
                if xyah:
                    vx = vy
                else:
                    vx = sp * means[t, 2]
                    vx = vx * vx
                r[t, 0] = (vx * f) * ns2
                r[t, 1] = (vy * f) * ns2
        m, P = update_position(means, covs, centres, r, min_size)
        return True, m, P

    @njit(cache=True, nogil=True)
    def stmp_centres(centres, heights, residual, w1, w2, w3, fc1_w, fc1_b, fc2_w, fc2_b, steps2,
                     steps3):  # pragma: no cover
        """``STMP._predict_screened`` of screened float64 ``centres`` (B, L, 2) and box ``heights`` (B,): the
        normalised features of ``social.stmp.normalise`` (the same float64 operations), :func:`stmp_forward`,
        the residual, and the next centres in pixels (B, 2) (``c_last + h * output``)."""
        B, L = centres.shape[0], centres.shape[1]
        x = np.empty((L, 4, B), np.float32)
        last = np.empty((B, 2))  # the last step's displacement features, added back with the residual
        for b in range(B):
            inv = 1.0 / heights[b]
            for t in range(L):
                for a in range(2):
                    x[t, a, b] = (centres[b, t, a] - centres[b, L - 1, a]) * inv
                    d = (centres[b, t, a] - centres[b, t - 1, a]) * inv if t else 0.0
                    x[t, 2 + a, b] = d
                    if t == L - 1:
                        last[b, a] = d
        out = stmp_forward(w1, w2, w3, fc1_w, fc1_b, fc2_w, fc2_b, x, steps2, steps3)
        res = np.empty((B, 2))
        for b in range(B):
            for a in range(2):
                o = np.float64(out[a, b])
                if residual:
                    o += last[b, a]
                res[b, a] = centres[b, L - 1, a] + o * heights[b]
        return res

    @njit(cache=True, nogil=True)
    def history_slots(ids, keys, key_slots):  # pragma: no cover
        """``TrackHistory._lookup`` without its memo: the slot of each id (-1: not held), by binary search of the
        sorted held ``keys`` (their slots ``key_slots``)."""
        out = np.full(ids.shape[0], -1, np.int64)
        if keys.shape[0] == 0:
            return out
        pos = np.searchsorted(keys, ids)
        for i in range(ids.shape[0]):
            p = min(pos[i], keys.shape[0] - 1)
            if keys[p] == ids[i]:
                out[i] = key_slots[p]
        return out

    @njit(cache=True, nogil=True)
    def handler_select(low_means, low_ids, high_means, high_ids, keys, key_slots, xyah, frame, gmcs, stmp, threshold,
                       min_speed, min_distance, length, min_size, frames, data, observed, run, last_frame,
                       last_observed, segment_start, capacity, never):  # pragma: no cover
        """GMCS and STMP selection of ``LowQualityHandler.step`` with the prediction anchor, no eligibility limit
        (``lowq_max_missed`` 0) and no decay: the NumPy path's values from the same
        operations (GMCS by :func:`gmcs_compensate`, the history by :func:`history_at`, :func:`history_observed_run`,
        :func:`history_window`).

        ``low_means`` (N, 9) and ``high_means`` (M, 9) checked finite, ``low_ids`` / ``high_ids`` their ids, looked up
        in the history's index ``keys`` / ``key_slots`` (:func:`history_slots`); ``xyah``: the means' size layout
        (else xywh); ``gmcs`` / ``stmp``: the config's switches;
        ``min_size``: STMP's smallest box side (-inf: none). Returns (use_gmcs (N,), GMCS centres (G, 2) of the
        True rows in order, STMP rows (R,) (indices into the low tracks), their windows (R, length, 2) and sizes
        (R, 2), the first low row with a width <= 0 where GMCS ran (-1: none; then nothing else was computed))."""
        n, m = low_means.shape[0], high_means.shape[0]
        low_slots = history_slots(low_ids, keys, key_slots)
        pos = np.empty((n, 2))
        size = np.empty((n, 2))
        vel = np.empty((n, 2))
        for i in range(n):
            h = low_means[i, 3]
            pos[i, 0], pos[i, 1] = low_means[i, 0], low_means[i, 1]
            size[i, 0] = low_means[i, 2] * h if xyah else low_means[i, 2]
            size[i, 1] = h
            vel[i, 0], vel[i, 1] = low_means[i, 4], low_means[i, 5]
        use_gmcs = np.zeros(n, np.bool_)
        gmcs_centres = np.empty((0, 2))
        no_rows = np.empty(0, np.int64)
        if gmcs and m > 0 and n > 0:
            width = np.empty(n)
            for i in range(n):
                width[i] = size[i, 0]
                if not width[i] > 0:
                    return use_gmcs, gmcs_centres, no_rows, np.empty((0, length, 2)), np.empty((0, 2)), i
            h_pos = np.empty((m, 2))
            h_vel = np.empty((m, 2))
            h_prev_vel = np.empty((m, 2))
            e, _, valid = history_at(frames, data, observed, history_slots(high_ids, keys, key_slots), frame - 1,
                                     capacity)
            for j in range(m):
                h_pos[j, 0], h_pos[j, 1] = high_means[j, 0], high_means[j, 1]
                h_vel[j, 0], h_vel[j, 1] = high_means[j, 4], high_means[j, 5]
                if valid[j]:
                    h_prev_vel[j, 0], h_prev_vel[j, 1] = e[j, 4], e[j, 5]
                else:
                    h_prev_vel[j, 0], h_prev_vel[j, 1] = h_vel[j, 0], h_vel[j, 1]
            prev_pos = np.empty((n, 2))
            for i in range(n):
                prev_pos[i, 0] = pos[i, 0] - vel[i, 0]
                prev_pos[i, 1] = pos[i, 1] - vel[i, 1]
            centres, has, _, _ = gmcs_compensate(pos, vel, width, prev_pos, vel, h_pos, h_vel, h_prev_vel,
                                                 threshold, min_speed, min_distance)
            k = 0
            for i in range(n):
                if has[i]:
                    k += 1
            gmcs_centres = np.empty((k, 2))
            k = 0
            for i in range(n):
                if has[i]:
                    use_gmcs[i] = True
                    gmcs_centres[k, 0], gmcs_centres[k, 1] = centres[i, 0], centres[i, 1]
                    k += 1
        if not stmp:
            return use_gmcs, gmcs_centres, no_rows, np.empty((0, length, 2)), np.empty((0, 2)), -1
        cand = np.flatnonzero(~use_gmcs)
        runs = history_observed_run(low_slots[cand], frame, run, last_frame, last_observed, segment_start, never)
        if not (runs >= length).any():
            return use_gmcs, gmcs_centres, no_rows, np.empty((0, length, 2)), np.empty((0, 2)), -1
        e, _, _, complete = history_window(frames, data, observed, low_slots[cand], frame, length, capacity)
        ready = np.zeros(cand.size, np.bool_)
        for c in range(cand.size):
            i = cand[c]
            ready[c] = runs[c] >= length and complete[c] and size[i, 0] >= min_size and size[i, 1] >= min_size
        rows = cand[ready]
        r = rows.size
        win = np.empty((r, length, 2))
        sizes = np.empty((r, 2))
        k = 0
        for c in range(cand.size):
            if ready[c]:
                for t in range(length):
                    win[k, t, 0], win[k, t, 1] = e[c, t, 0], e[c, t, 1]
                sizes[k, 0], sizes[k, 1] = size[cand[c], 0], size[cand[c], 1]
                k += 1
        return use_gmcs, gmcs_centres, rows, win, sizes, -1

    @njit(cache=True, nogil=True)
    def history_record_held(ids, frame, means, xyah, observed, keys, key_slots, frames, data, obs_ring, last_frame,
                            last_observed, run, segment_start, capacity):  # pragma: no cover
        """``LowQualityHandler.record``'s write when every id is held already (the common frame): the entries
        ``[cx, cy, w, h, vx, vy]`` from (N, 9) ``means`` (w = a * h for xyah, as there) written by
        :func:`history_write`. Returns False, having written nothing, where the general path must run (an id not
        held, a frame not after a track's last one, a non-finite width)."""
        n = ids.shape[0]
        slots = history_slots(ids, keys, key_slots)
        values = np.empty((n, 6))
        for i in range(n):
            if slots[i] < 0 or last_frame[slots[i]] >= frame:
                return False
            for k in range(6):
                values[i, k] = means[i, k]
            if xyah:
                values[i, 2] = values[i, 2] * values[i, 3]
                if not math.isfinite(values[i, 2]):
                    return False
        history_write(slots, frame, values, observed, frames, data, obs_ring, last_frame, last_observed, run,
                      segment_start, capacity)
        return True

    @njit(cache=True, nogil=True)
    def camera_motion9(means, covs, R, t, B):  # pragma: no cover
        """``motion.cmc.camera_motion`` of (N, 9) means and (N, 9, 9) covariances (N >= 1): ``T = blockdiag(R, B,
        R, B, c)`` with ``B`` the (2, 2) size block (R, |R| or I), ``c = |R u|`` (``sqrt|det R|`` for a standing
        track); ``mean <- T mean + [t, 0...]``, ``P <- sym(T P T^T)``, using T's 2x2 block structure (not equal to
        the bit to the NumPy products, whose summation order is the BLAS's)."""
        n = means.shape[0]
        m_out = np.empty((n, 9))
        p_out = np.empty((n, 9, 9))
        T = np.zeros((9, 9))
        for b in range(4):
            blk = R if b % 2 == 0 else B
            for r in range(2):
                for k in range(2):
                    T[2 * b + r, 2 * b + k] = blk[r, k]
        still = math.sqrt(abs(R[0, 0] * R[1, 1] - R[0, 1] * R[1, 0]))
        TP = np.empty((9, 9))
        A = np.empty((9, 9))
        for i in range(n):
            m = means[i]
            P = covs[i]
            vx, vy = m[4], m[5]
            speed = math.hypot(vx, vy)
            if speed > 0:
                ux, uy = vx / speed, vy / speed
                T[8, 8] = math.hypot(R[0, 0] * ux + R[0, 1] * uy, R[1, 0] * ux + R[1, 1] * uy)
            else:
                T[8, 8] = still
            for r in range(8):
                lo = r - r % 2
                m_out[i, r] = T[r, lo] * m[lo] + T[r, lo + 1] * m[lo + 1]
            m_out[i, 8] = T[8, 8] * m[8]
            m_out[i, 0] += t[0]
            m_out[i, 1] += t[1]
            for r in range(9):  # T P: row r of T is nonzero in its own block only
                if r == 8:
                    for j in range(9):
                        TP[8, j] = T[8, 8] * P[8, j]
                else:
                    lo = r - r % 2
                    for j in range(9):
                        TP[r, j] = T[r, lo] * P[lo, j] + T[r, lo + 1] * P[lo + 1, j]
            for r in range(9):  # (T P) T^T
                for j in range(9):
                    if j == 8:
                        A[r, 8] = TP[r, 8] * T[8, 8]
                    else:
                        lo = j - j % 2
                        A[r, j] = TP[r, lo] * T[j, lo] + TP[r, lo + 1] * T[j, lo + 1]
            for r in range(9):
                for j in range(9):
                    p_out[i, r, j] = 0.5 * (A[r, j] + A[j, r])
        return m_out, p_out

    @njit(cache=True, nogil=True)
    def kalman_update4(mean, cov, z, r, min_size):  # pragma: no cover
        """``VACKF.update`` of one checked state: (9,) ``mean``, (9, 9) ``cov``, the box ``z`` (4,) measuring
        ``mean[:4]`` with variances ``r`` (4,). ``S = P[:4, :4] + diag(r)`` by its Cholesky factor (not LAPACK's
        ``dposv``: equal to ~1e-16 relative, not to the bit), ``K^T = S^-1 P[:4, :]``, ``mean + (z - mean[:4]) K^T``,
        ``P - P[:, :4] K^T`` symmetrised, sizes floored at ``min_size``. Returns (ok, mean, cov, nis), ``nis`` the
        normalised innovation squared ``y^T S^-1 y`` of ``y = z - mean[:4]``; not ok (S not positive definite in
        floating point): nothing computed."""
        L = np.zeros((4, 4))
        for j in range(4):
            d = cov[j, j] + r[j]
            for k in range(j):
                d -= L[j, k] * L[j, k]
            if not d > 0:
                return False, mean, cov, 0.0
            L[j, j] = math.sqrt(d)
            for i in range(j + 1, 4):
                t = cov[i, j]
                for k in range(j):
                    t -= L[i, k] * L[j, k]
                L[i, j] = t / L[j, j]
        Kt = np.empty((4, 9))
        for c in range(9):  # L L^T x = P[:4, c]
            for i in range(4):
                t = cov[i, c]
                for k in range(i):
                    t -= L[i, k] * Kt[k, c]
                Kt[i, c] = t / L[i, i]
            for i in range(3, -1, -1):
                t = Kt[i, c]
                for k in range(i + 1, 4):
                    t -= L[k, i] * Kt[k, c]
                Kt[i, c] = t / L[i, i]
        y0, y1, y2, y3 = z[0] - mean[0], z[1] - mean[1], z[2] - mean[2], z[3] - mean[3]
        u0 = y0 / L[0, 0]  # L u = y; nis = |u|^2
        u1 = (y1 - L[1, 0] * u0) / L[1, 1]
        u2 = (y2 - L[2, 0] * u0 - L[2, 1] * u1) / L[2, 2]
        u3 = (y3 - L[3, 0] * u0 - L[3, 1] * u1 - L[3, 2] * u2) / L[3, 3]
        nis = u0 * u0 + u1 * u1 + u2 * u2 + u3 * u3
        m_out = np.empty(9)
        for c in range(9):
            m_out[c] = mean[c] + (y0 * Kt[0, c] + y1 * Kt[1, c] + y2 * Kt[2, c] + y3 * Kt[3, c])
        A = np.empty((9, 9))
        for i in range(9):
            for c in range(9):
                A[i, c] = cov[i, c] - (cov[i, 0] * Kt[0, c] + cov[i, 1] * Kt[1, c] + cov[i, 2] * Kt[2, c]
                                       + cov[i, 3] * Kt[3, c])
        p_out = np.empty((9, 9))
        for i in range(9):
            for c in range(9):
                p_out[i, c] = (A[i, c] + A[c, i]) * 0.5
        if m_out[2] < min_size:
            m_out[2] = min_size
        if m_out[3] < min_size:
            m_out[3] = min_size
        return True, m_out, p_out, nis

    @njit(cache=True, nogil=True)
    def kalman_update4_box(mean, cov, z, xyah, fixed, fixed_r, sp, f, aspect_var, min_size):  # pragma: no cover
        """``VACKF.update`` in one call: the input checks (every entry of ``mean`` (9,), ``cov`` (9, 9), ``z`` (4,)
        finite; the mean's and the box's sizes > 0), R's diagonal as ``VACKF.update`` builds it (``fixed``:
        ``fixed_r f``; else ``(sp h)^2 f`` for the xyah position entries and ``aspect_var f`` for the aspect,
        ``(sp w)^2 f``, ``(sp h)^2 f`` for xywh), then :func:`kalman_update4`. Returns (status, mean, cov, nis):
        status 0 done, 1 S not positive definite in floating point, 2 an input failed its checks (nothing
        computed for 1 and 2; the caller's reference path names the problem)."""
        for i in range(9):
            if not math.isfinite(mean[i]):
                return 2, mean, cov, 0.0
            for j in range(9):
                if not math.isfinite(cov[i, j]):
                    return 2, mean, cov, 0.0
        for i in range(4):
            if not math.isfinite(z[i]):
                return 2, mean, cov, 0.0
        w, h = mean[2], mean[3]
        if not (w > 0 and h > 0 and z[2] > 0 and z[3] > 0):
            return 2, mean, cov, 0.0
        r = np.empty(4)
        if fixed:
            for i in range(4):
                r[i] = fixed_r[i] * f
        elif xyah:
            t = sp * h
            rp = t * t * f
            r[0] = rp
            r[1] = rp
            r[2] = aspect_var * f
            r[3] = rp
        else:
            tw = sp * w
            th = sp * h
            r[0] = tw * tw * f
            r[1] = th * th * f
            r[2] = r[0]
            r[3] = r[1]
        ok, m_out, p_out, nis = kalman_update4(mean, cov, z, r, min_size)
        return (0 if ok else 1), m_out, p_out, nis

    @njit(cache=True, nogil=True)
    def process_var_disc(means, xyah, adaptive, fixed, qc_h, qc_w, qc_0, fixed_q9, q_disc, sa):  # pragma: no cover
        """``VACKF._base_process_var(means) * VACKF._q_disc`` (N, 9): the host-scaled noise, or (``fixed``) the
        constant ``fixed_q9`` with the acceleration's ``(sa r)^2``; the same operations in the same order, so equal
        to the bit."""
        n = means.shape[0]
        out = np.empty((n, 9))
        for t in range(n):
            w = means[t, 2]
            h = means[t, 3]
            h2 = h * h
            if fixed:
                for j in range(9):
                    out[t, j] = fixed_q9[j] * q_disc[j]
            elif xyah:  # (the acceleration's h^2 coefficient is in qc_h when adaptive)
                for j in range(9):
                    out[t, j] = (h2 * qc_h[j] + qc_0[j]) * q_disc[j]
            else:
                w2 = w * w
                for j in range(9):
                    out[t, j] = (w2 * qc_w[j] + h2 * qc_h[j]) * q_disc[j]
            if adaptive and (fixed or not xyah):  # the acceleration's (sa r)^2, r of VACKF._acc_scale
                if xyah:
                    a = sa * h
                else:
                    vx = means[t, 4]
                    vy = means[t, 5]
                    s2 = vx * vx + vy * vy
                    if s2 > 0:
                        r2 = (w * w * vx * vx + h * h * vy * vy) / max(s2, 1e-300)
                    else:
                        r2 = 0.5 * (w * w + h * h)
                    a = sa * math.sqrt(r2)
                out[t, 8] = (a * a) * q_disc[8]
        return out

    @njit(cache=True, nogil=True)
    def boxes_valid(boxes, extra):  # pragma: no cover
        """Whether every row of the (N, 4) ``x1, y1, x2, y2`` boxes is finite with ``x2 > x1`` and ``y2 > y1`` and
        every entry of ``extra`` (N, k) (scores, classes) is finite: ``valid_detection_mask(boxes, extra).all()``."""
        for i in range(boxes.shape[0]):
            x1, y1, x2, y2 = boxes[i, 0], boxes[i, 1], boxes[i, 2], boxes[i, 3]
            if not (math.isfinite(x1) and math.isfinite(y1) and math.isfinite(x2) and math.isfinite(y2)):
                return False
            if not (x2 > x1 and y2 > y1):
                return False
            for j in range(extra.shape[1]):
                if not math.isfinite(extra[i, j]):
                    return False
        return True

    # ---- STMP's cascade LSTM ------------------------------------------------------------------------------------
    # tanh(x) = sign(x) (1 - t) / (1 + t) with t = exp(-2 min(|x|, 9)) (tanh(9) is 1 in float32 to 3e-8); the
    # exponential by the range reduction a = k ln2 + r, |r| <= ln2 / 2 (ln2 split in a short high part and a low
    # part, so that k ln2 is exact), the degree-7 Taylor polynomial of exp(r) (truncation < 6e-9 relative) and 2^k
    # from its exponent bits. Every step is a vectorisable float32 operation (no libm call per element).
    _LN2_HI = np.float32(0.693359375)
    _LN2_LO = np.float32(-2.12194440e-4)
    _LOG2E = np.float32(1.4426950408889634)
    _E2, _E3, _E4 = np.float32(1 / 2), np.float32(1 / 6), np.float32(1 / 24)
    _E5, _E6, _E7 = np.float32(1 / 120), np.float32(1 / 720), np.float32(1 / 5040)

    @njit(cache=True, nogil=True, fastmath=True, error_model="numpy")
    def _tanh_into(x, out, poly, bits, scale):  # pragma: no cover
        """out[i] = tanh(x[i]) for float32 (n,) ``x``; ``poly`` (n,) float32 and ``bits`` (n,) int32 are scratch,
        ``scale`` the float32 view of ``bits``. ``out`` may be ``x``."""
        n = x.shape[0]
        one = np.float32(1.0)
        for i in range(n):
            a = np.float32(-2.0) * min(abs(x[i]), np.float32(9.0))
            k = np.floor(a * _LOG2E + np.float32(0.5))
            r = (a - k * _LN2_HI) - k * _LN2_LO
            q = _E7 * r + _E6
            q = q * r + _E5
            q = q * r + _E4
            q = q * r + _E3
            q = q * r + _E2
            q = q * r + one
            poly[i] = q * r + one
            bits[i] = (np.int32(k) + np.int32(127)) << np.int32(23)
        for i in range(n):
            t = poly[i] * scale[i]
            out[i] = math.copysign((one - t) / (one + t), x[i])

    @njit(cache=True, nogil=True)
    def _lstm_stage(w, col, H, z, c, poly, bits, scale, th):  # pragma: no cover
        """One LSTM stage over ``col`` (T + 1, H + n_in + 1, B) float32, ``col[t] = [h_{t-1}; x_t; 1]``: step t
        writes h_t into ``col[t + 1, :H]``. ``w`` (4H, H + n_in + 1) is STMP's stage matrix (gate rows i, f, o
        pre-scaled by 1/2, then g), so that sigmoid(u) = 0.5 tanh(u / 2) + 0.5 and one tanh serves all four gates.
        ``z`` (4H, B), ``c`` (H, B), ``th`` (H * B,) and the (4H * B,) tanh scratch are work arrays."""
        B = z.shape[1]
        nh = H * B
        zf = z.reshape(-1)
        cf = c.reshape(-1)
        half = np.float32(0.5)
        for t in range(col.shape[0] - 1):
            np.dot(w, col[t], z)
            _tanh_into(zf, zf, poly, bits, scale)
            for i in range(3 * nh):
                zf[i] = half * zf[i] + half  # i, f, o are sigmoids now
            if t:
                for i in range(nh):
                    cf[i] = zf[nh + i] * cf[i] + zf[i] * zf[3 * nh + i]
            else:  # c_{-1} = 0
                for i in range(nh):
                    cf[i] = zf[i] * zf[3 * nh + i]
            _tanh_into(cf, th, poly, bits, scale)
            h = col[t + 1, :H]
            for j in range(H):
                for b in range(B):
                    h[j, b] = zf[2 * nh + j * B + b] * th[j * B + b]

    @njit(cache=True, nogil=True)
    def stmp_forward(w1, w2, w3, fc1_w, fc1_b, fc2_w, fc2_b, x, steps2, steps3):  # pragma: no cover
        """STMP's network on ``x`` (T, n_in, B) float32 features (time, feature, batch): stage 1 over all T
        steps, stage 2 over its last ``steps2`` outputs, stage 3 over the last ``steps3`` of those, then
        FC1 + ReLU and FC2 on stage 3's last hidden state. Returns (2, B) float32 (before the residual)."""
        T, n_in, B = x.shape
        H = fc1_w.shape[0]
        z = np.empty((4 * H, B), np.float32)
        c = np.empty((H, B), np.float32)
        poly = np.empty(4 * H * B, np.float32)
        bits = np.empty(4 * H * B, np.int32)
        scale = bits.view(np.float32)
        th = np.empty(H * B, np.float32)
        col1 = np.empty((T + 1, H + n_in + 1, B), np.float32)
        col1[0, :H] = 0.0
        col1[:T, H : H + n_in] = x
        col1[:, H + n_in] = 1.0
        _lstm_stage(w1, col1, H, z, c, poly, bits, scale, th)
        col2 = np.empty((steps2 + 1, 2 * H + 1, B), np.float32)
        col2[0, :H] = 0.0
        col2[:steps2, H : 2 * H] = col1[T + 1 - steps2 :, :H]
        col2[:, 2 * H] = 1.0
        _lstm_stage(w2, col2, H, z, c, poly, bits, scale, th)
        col3 = np.empty((steps3 + 1, 2 * H + 1, B), np.float32)
        col3[0, :H] = 0.0
        col3[:steps3, H : 2 * H] = col2[steps2 + 1 - steps3 :, :H]
        col3[:, 2 * H] = 1.0
        _lstm_stage(w3, col3, H, z, c, poly, bits, scale, th)
        hidden = np.empty((H, B), np.float32)
        hidden[:] = col3[steps3, :H]
        u = np.dot(fc1_w, hidden)
        for j in range(H):
            for b in range(B):
                u[j, b] = max(u[j, b] + fc1_b[j, 0], np.float32(0.0))
        out = np.dot(fc2_w, u)
        for j in range(2):
            for b in range(B):
                out[j, b] += fc2_b[j, 0]
        return out


def describe() -> str:
    """Whether the kernels run, for result stamps: ``compiled kernels on (numba X)`` or ``compiled kernels off``."""
    if not ENABLED:
        return "compiled kernels off"
    import numba

    return f"compiled kernels on (numba {numba.__version__})"
