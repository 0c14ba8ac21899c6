"""STMP — Spatio-Temporal Memory Prediction (paper §3.E, Fig. 4, Eq. 10).

A cascade of three LSTM stages whose time steps decrease, then two fully connected layers. Input: the last
``history_length = 8`` observed box centres of a track; output: its centre in the next frame.

Architecture (the paper states "three-stage cascading LSTM ... time steps gradually decreasing" without numbers;
ours are **8 -> 4 -> 2**):

* stage 1: LSTM(``IN_FEATURES`` -> H) over all 8 time steps;
* stage 2: LSTM(H -> H) over the **last 4** outputs of stage 1;
* stage 3: LSTM(H -> H) over the **last 2** outputs of stage 2;
* FC1 (H -> H) + ReLU on stage 3's final hidden state, FC2 (H -> 2).

H (``hidden``) is stored with the weights; the shipped models use H = 32 (see their cards). With ``residual=True``
(the shipped models) FC2's output is added to the last normalised displacement ``(c_7 - c_6) / h``: the network
learns a correction to constant velocity rather than the whole step. This is our choice, not the paper's, and it
matters little: on the MOT17 val half, against the same recipe predicting the offset directly, the 1-step mean error
was 1.037 vs 1.034 px and the 10-step error 12.09 vs 12.27 px (18-frame windows; benchmarks/results/stmp.md gives
the shipped model's figures). Training also mirrors a random half of each batch left-right (x -> -x), which is
physically valid for both datasets; without it the MOT17 model overfitted (train / held-out loss 0.00016 / 0.00027
vs 0.00023 / 0.00024 with it) and was ~3 % worse on the val half at 1 and 10 steps.

Normalisation (why one model works at any resolution and frame size). With centres ``c_0..c_7`` (c_7 the latest)
and the latest box height ``h`` (``sizes[:, 1]``), the network sees, per time step t,

    ( (c_t - c_7) / h ,  (c_t - c_{t-1}) / h )     (4 numbers; the difference is 0 at t = 0)

and predicts ``(c_8 - c_7) / h``; the pixel prediction is ``c_7 + h * output``. Offsets from the last centre make the
prediction translation-equivariant (shift the history by d, the prediction shifts by d), and dividing by the box
height makes it scale-equivariant (scale centres and sizes by s, the prediction scales by s about the origin). Both
hold exactly up to float rounding and are tested. The box height is used rather than the width because a
pedestrian's width changes with the gait while its height is stable. Training minimises Eq. 10's MSE in this
normalised space (units: box heights squared), so a 1080p sequence does not dominate a 480p one.

Inference runs a float32 forward pass of the trained torch module (``build_module``, used for training) outside
torch: for up to ``KERNEL_MAX_BATCH`` tracks the compiled ``kernels.stmp_forward`` / ``kernels.stmp_centres``
where numba is installed, else the NumPy pass ``STMP._predict_normalised_numpy``; each agrees with the torch module
to ~1e-6 in normalised units, and the two with each other to ~1e-7 (tested). At the tracker's batch sizes per-call
overhead dominates, which is why neither is a torch call: ``benchmarks/results/stmp.md`` times torch against the
NumPy pass, ``benchmarks/results/stmp_kernel.md`` the kernel against the NumPy pass.

Weights: ``STMP.pretrained("mot17" | "uavdt")`` loads ``socialtrack_plugins/weights/stmp_<name>.pt`` with
``torch.load(weights_only=True)`` and checks its sha256 against the JSON model card next to it
(``social/stmp_weights.py``). A missing file raises ``FileNotFoundError``; a corrupted file, a card that does not
match, a file torch cannot read as plain tensors, or weights with a NaN / inf (even when the card matches) raise
``STMPWeightsError``.

Inputs: ``predict`` / ``rollout`` refuse non-finite centres or sizes and boxes smaller than ``MIN_SIZE`` (1e-3 px)
in width or height (the features divide by the height; a smaller box is degenerate, not a person).
"""
from __future__ import annotations

from pathlib import Path
from typing import Any, Mapping

import numpy as np

import socialtrack_plugins.kernels as _kernels
from socialtrack_plugins.social.stmp_weights import (  # noqa: F401  (WEIGHTS_DIR, SHIPPED, sha256_file: public here)
    SHIPPED,
    WEIGHTS_DIR,
    STMPWeightsError,
    read_card,
    resolve,
    sha256_file,
)

HISTORY_LENGTH = 8
STAGE_STEPS = (8, 4, 2)
IN_FEATURES = 4
CHECKPOINT_FORMAT = "socialtrack-stmp"
CHECKPOINT_VERSION = 1
NORMALISER = "offset_from_last_centre/box_height"
#: smallest box width / height (pixels) ``predict`` accepts
MIN_SIZE = 1e-3
#: largest batch sent to the compiled forward ``kernels.stmp_forward``; larger batches take the NumPy pass, which
#: is faster from about 40 tracks on (benchmarks/results/stmp_kernel.md)
KERNEL_MAX_BATCH = 32


# ---------------------------------------------------------------------------------------------------------------
# normalisation (shared by training, inference and the benchmark)
# ---------------------------------------------------------------------------------------------------------------
def _check_inputs(centres: Any, sizes: Any) -> tuple[np.ndarray, np.ndarray]:
    c = np.asarray(centres, dtype=np.float64)
    s = np.asarray(sizes, dtype=np.float64)
    if c.ndim != 3 or c.shape[1:] != (HISTORY_LENGTH, 2):
        raise ValueError(f"centres must have shape (B, {HISTORY_LENGTH}, 2); got {c.shape}")
    if s.shape != (c.shape[0], 2):
        raise ValueError(f"sizes must have shape (B, 2) = ({c.shape[0]}, 2) [w, h]; got {s.shape}")
    if not np.isfinite(c).all():
        raise ValueError("centres contain NaN or inf")
    if not np.isfinite(s).all():
        raise ValueError("sizes contain NaN or inf")
    if c.shape[0] and not (s >= MIN_SIZE).all():
        bad = int(np.flatnonzero((s < MIN_SIZE).any(axis=1))[0])
        raise ValueError(f"sizes: every box width and height must be >= MIN_SIZE = {MIN_SIZE} px; row {bad} is "
                         f"{s[bad].tolist()} [w, h]")
    return c, s


def normalise(centres: np.ndarray, heights: np.ndarray) -> np.ndarray:
    """(B, 8, 2) pixel centres and (B,) heights -> (B, 8, 4) network input (see the module docstring)."""
    inv = (1.0 / heights)[:, None, None]
    feats = np.empty(centres.shape[:2] + (IN_FEATURES,), dtype=np.float64)
    feats[:, :, 0:2] = (centres - centres[:, -1:, :]) * inv
    feats[:, 0, 2:4] = 0.0
    feats[:, 1:, 2:4] = (centres[:, 1:, :] - centres[:, :-1, :]) * inv
    return feats


# ---------------------------------------------------------------------------------------------------------------
# torch module (training); imported lazily so that inference never needs torch beyond loading
# ---------------------------------------------------------------------------------------------------------------
def build_module(hidden: int = 32, residual: bool = True):
    """The cascade LSTM as a ``torch.nn.Module``: input (B, 8, 4) normalised features, output (B, 2) normalised offset.

    ``residual``: the network's FC2 output is added to the last normalised displacement (c_7 - c_6) / h, i.e. it
    learns a correction to constant velocity (see the module docstring)."""
    import torch
    from torch import nn

    class CascadeLSTM(nn.Module):
        def __init__(self, hidden: int, residual: bool) -> None:
            super().__init__()
            self.hidden = int(hidden)
            self.residual = bool(residual)
            self.lstm1 = nn.LSTM(IN_FEATURES, hidden, batch_first=True)
            self.lstm2 = nn.LSTM(hidden, hidden, batch_first=True)
            self.lstm3 = nn.LSTM(hidden, hidden, batch_first=True)
            self.fc1 = nn.Linear(hidden, hidden)
            self.fc2 = nn.Linear(hidden, 2)

        def forward(self, x: "torch.Tensor") -> "torch.Tensor":
            y1, _ = self.lstm1(x)  # 8 steps
            y2, _ = self.lstm2(y1[:, -STAGE_STEPS[1] :])  # last 4
            _, (h3, _) = self.lstm3(y2[:, -STAGE_STEPS[2] :])  # last 2
            out = self.fc2(torch.relu(self.fc1(h3[-1])))
            return out + x[:, -1, 2:4] if self.residual else out

    return CascadeLSTM(hidden, residual)


def checkpoint_dict(module) -> dict:
    """What ``torch.save`` writes: plain types and tensors only, so ``torch.load(weights_only=True)`` accepts it."""
    return {
        "format": CHECKPOINT_FORMAT,
        "version": CHECKPOINT_VERSION,
        "hidden": int(module.hidden),
        "residual": bool(module.residual),
        "stage_steps": list(STAGE_STEPS),
        "history_length": HISTORY_LENGTH,
        "normaliser": NORMALISER,
        "state_dict": {k: v.detach().cpu().clone() for k, v in module.state_dict().items()},
    }


# ---------------------------------------------------------------------------------------------------------------
# the predictor
# ---------------------------------------------------------------------------------------------------------------
class STMP:
    """Batched next-centre predictor (paper §3.E). Numpy in, numpy out; see the module docstring.

    ``STMP.pretrained(name)`` or ``STMP.from_state_dict(state_dict, hidden)``; then
    ``predict(centres (B, 8, 2), sizes (B, 2) [w, h]) -> (B, 2)`` next centres in pixels.
    """

    history_length = HISTORY_LENGTH
    stage_steps = STAGE_STEPS
    min_size = MIN_SIZE
    """Boxes narrower or lower than this (pixels) are refused by ``predict`` (the handler leaves them alone)."""

    def __init__(
        self, params: Mapping[str, np.ndarray], hidden: int, card: Mapping[str, Any] | None = None, residual: bool = True
    ) -> None:
        self.hidden = int(hidden)
        self.residual = bool(residual)
        self.card = dict(card or {})
        H = self.hidden
        f32 = np.float32
        # torch's gate order is (i, f, g, o); reorder to (i, f, o, g) so the three sigmoid gates are one contiguous
        # block, and pre-scale their rows by 1/2: sigmoid(z) = 0.5 * tanh(z / 2) + 0.5, so one tanh over all four
        # gates serves every gate non-linearity of a step. Each stage keeps one matrix [W_hh | W_ih | b]
        # (4H, H + n_in + 1): a step is one product with the column [h_{t-1}; x_t; 1], whose h part the previous
        # step writes in place. States are kept transposed, (features, B), so that each gate block is a contiguous
        # row range (strided column slices cost several times more in numpy).
        perm = np.r_[0:H, H : 2 * H, 3 * H : 4 * H, 2 * H : 3 * H]
        scale = np.r_[np.full(3 * H, 0.5), np.ones(H)]
        self._stages = []
        for k, n_in in zip((1, 2, 3), (IN_FEATURES, H, H)):
            try:
                w_ih = np.asarray(params[f"lstm{k}.weight_ih_l0"], dtype=np.float64)
                w_hh = np.asarray(params[f"lstm{k}.weight_hh_l0"], dtype=np.float64)
                b = np.asarray(params[f"lstm{k}.bias_ih_l0"], dtype=np.float64) + np.asarray(
                    params[f"lstm{k}.bias_hh_l0"], dtype=np.float64
                )
            except KeyError as exc:
                raise STMPWeightsError(f"STMP state_dict lacks {exc}") from exc
            if w_ih.shape != (4 * H, n_in) or w_hh.shape != (4 * H, H) or b.shape != (4 * H,):
                raise STMPWeightsError(
                    f"lstm{k} weights have shapes {w_ih.shape}, {w_hh.shape}, {b.shape}; expected "
                    f"{(4 * H, n_in)}, {(4 * H, H)}, {(4 * H,)} for hidden={H}"
                )
            self._stages.append(np.ascontiguousarray(np.hstack([w_hh, w_ih, b[:, None]])[perm] * scale[:, None], dtype=f32))
        try:
            self._fc1_w = np.ascontiguousarray(params["fc1.weight"], dtype=f32)
            self._fc1_b = np.ascontiguousarray(np.asarray(params["fc1.bias"])[:, None], dtype=f32)
            self._fc2_w = np.ascontiguousarray(params["fc2.weight"], dtype=f32)
            self._fc2_b = np.ascontiguousarray(np.asarray(params["fc2.bias"])[:, None], dtype=f32)
        except KeyError as exc:
            raise STMPWeightsError(f"STMP state_dict lacks {exc}") from exc
        if self._fc1_w.shape != (H, H) or self._fc2_w.shape != (2, H) or self._fc2_b.shape != (2, 1):
            raise STMPWeightsError(f"fc weights have shapes {self._fc1_w.shape}, {self._fc2_w.shape}; hidden={H}")
        layers = {"lstm1": self._stages[0], "lstm2": self._stages[1], "lstm3": self._stages[2],
                  "fc1": np.hstack([self._fc1_w, self._fc1_b]), "fc2": np.hstack([self._fc2_w, self._fc2_b])}
        bad = [k for k, w in layers.items() if not np.isfinite(w).all()]
        if bad:
            raise STMPWeightsError(f"STMP weights contain NaN or inf (in float32) in {', '.join(bad)} (a diverged "
                                   "training run?)")
        #: the weights in the compiled kernels' argument order (three stage matrices, FC1, FC2)
        self._weights = (*self._stages, self._fc1_w, self._fc1_b, self._fc2_w, self._fc2_b)

    # ---- construction --------------------------------------------------------------------------------------
    @classmethod
    def from_state_dict(
        cls, state_dict: Mapping[str, Any], hidden: int, card: Mapping[str, Any] | None = None, residual: bool = True
    ) -> "STMP":
        params = {k: (v.detach().cpu().numpy() if hasattr(v, "detach") else np.asarray(v)) for k, v in state_dict.items()}
        return cls(params, hidden, card, residual)

    @classmethod
    def from_module(cls, module) -> "STMP":
        return cls.from_state_dict(module.state_dict(), module.hidden, residual=module.residual)

    @classmethod
    def pretrained(cls, name: str = "mot17") -> "STMP":
        """Load shipped weights ("mot17", "uavdt") or a ``.pt`` path whose card is the same path with ``.json``."""
        if not isinstance(name, (str, Path)):
            raise ValueError(f"STMP weights name must be a string; got {type(name).__name__}")
        return cls.load(*resolve(name))

    @classmethod
    def load(cls, pt: str | Path, card_path: str | Path) -> "STMP":
        pt, card_path = Path(pt), Path(card_path)
        card = read_card(pt, card_path)
        import torch

        try:
            ckpt = torch.load(pt, map_location="cpu", weights_only=True)
        except Exception as exc:  # torch raises several types for a damaged archive
            raise STMPWeightsError(
                f"STMP weights {pt} cannot be read by torch.load(weights_only=True) ({type(exc).__name__}): not an "
                "STMP checkpoint written by socialtrack train-stmp, or a damaged one; retrain or restore the file"
            ) from None
        if not isinstance(ckpt, dict) or ckpt.get("format") != CHECKPOINT_FORMAT:
            raise STMPWeightsError(f"{pt} is not a {CHECKPOINT_FORMAT} checkpoint")
        if ckpt.get("version") != CHECKPOINT_VERSION:
            raise STMPWeightsError(f"{pt}: checkpoint version {ckpt.get('version')!r}, expected {CHECKPOINT_VERSION}")
        for key, want in (("stage_steps", list(STAGE_STEPS)), ("history_length", HISTORY_LENGTH), ("normaliser", NORMALISER)):
            if ckpt.get(key) != want:
                raise STMPWeightsError(f"{pt}: {key}={ckpt.get(key)!r}, this code implements {want!r}")
        arch = card.get("architecture", {})
        if not isinstance(ckpt.get("hidden"), int) or not isinstance(ckpt.get("state_dict"), dict):
            raise STMPWeightsError(f"{pt}: checkpoint lacks an int 'hidden' or a 'state_dict'")
        if arch.get("hidden") is not None and int(arch["hidden"]) != int(ckpt["hidden"]):
            raise STMPWeightsError(f"{pt}: hidden={ckpt['hidden']} but card {card_path.name} says {arch['hidden']}")
        try:
            if not isinstance(ckpt.get("residual"), bool):
                raise STMPWeightsError(f"{pt}: checkpoint lacks the bool 'residual'")
            return cls.from_state_dict(ckpt["state_dict"], int(ckpt["hidden"]), card, ckpt["residual"])
        except KeyError as exc:
            raise STMPWeightsError(f"{pt}: state_dict lacks {exc}") from exc

    # ---- inference -----------------------------------------------------------------------------------------
    def _lstm(self, k: int, x: np.ndarray) -> np.ndarray:
        """One LSTM stage over x (T, n_in, B) float32; returns all hidden states (T, H, B) (a view)."""
        w = self._stages[k]
        T, n_in, B = x.shape
        H = self.hidden
        # col[t] = [h_{t-1}; x_t; 1]: step t writes h_t into col[t + 1]
        col = np.empty((T + 1, H + n_in + 1, B), dtype=np.float32)
        col[0, :H] = 0.0
        col[:T, H : H + n_in] = x
        col[:, H + n_in] = 1.0
        z = np.empty((4 * H, B), dtype=np.float32)
        sig, g = z[: 3 * H], z[3 * H :]
        i, f, o = z[:H], z[H : 2 * H], z[2 * H : 3 * H]
        c = np.empty((H, B), dtype=np.float32)
        tmp = np.empty((H, B), dtype=np.float32)
        for t in range(T):
            np.matmul(w, col[t], out=z)
            np.tanh(z, out=z)
            sig *= 0.5
            sig += 0.5  # i, f, o are sigmoids now
            if t:
                c *= f
                np.multiply(i, g, out=tmp)
                c += tmp
            else:  # c_{-1} = 0
                np.multiply(i, g, out=c)
            np.tanh(c, out=tmp)
            np.multiply(o, tmp, out=col[t + 1, :H])
        return col[1:, :H]

    def predict_normalised(self, feats: np.ndarray) -> np.ndarray:
        """(B, 8, 4) normalised features -> (B, 2) normalised next offsets (the trained network, in float32):
        the compiled ``kernels.stmp_forward`` where the kernels run and B <= ``KERNEL_MAX_BATCH``, else
        :meth:`_predict_normalised_numpy`."""
        if not _kernels.ENABLED or _kernels.stmp_forward is None or len(feats) > KERNEL_MAX_BATCH:
            return self._predict_normalised_numpy(feats)
        return self._predict_normalised_kernel(feats)

    def _predict_normalised_kernel(self, feats: np.ndarray) -> np.ndarray:
        """:meth:`predict_normalised` through ``kernels.stmp_forward`` at any batch size (the kernels must run)."""
        x = np.ascontiguousarray(np.asarray(feats).transpose(1, 2, 0), dtype=np.float32)
        out = _kernels.stmp_forward(*self._weights, x, STAGE_STEPS[1], STAGE_STEPS[2]).T.astype(np.float64)
        if self.residual:
            out += feats[:, -1, 2:4]
        return out

    def _predict_normalised_numpy(self, feats: np.ndarray) -> np.ndarray:
        """:meth:`predict_normalised` in NumPy: the reference of ``kernels.stmp_forward``."""
        x = np.ascontiguousarray(np.asarray(feats).transpose(1, 2, 0), dtype=np.float32)
        y1 = self._lstm(0, x)
        y2 = self._lstm(1, y1[-STAGE_STEPS[1] :])
        y3 = self._lstm(2, y2[-STAGE_STEPS[2] :])
        z = self._fc1_w @ y3[-1]
        z += self._fc1_b
        np.maximum(z, 0.0, out=z)
        out = (self._fc2_w @ z + self._fc2_b).T.astype(np.float64)
        if self.residual:
            out += feats[:, -1, 2:4]
        return out

    def predict(self, centres: np.ndarray, sizes: np.ndarray) -> np.ndarray:
        """Next centres (B, 2) in pixels from the last 8 centres (B, 8, 2) and the latest sizes (B, 2) [w, h]."""
        return self._predict_screened(*_check_inputs(centres, sizes))

    def _predict_screened(self, c: np.ndarray, s: np.ndarray) -> np.ndarray:
        """:meth:`predict` of input that passed its checks: float64 centres (B, 8, 2) and sizes (B, 2), finite,
        sizes >= ``MIN_SIZE`` (the handler screens its windows and sizes itself)."""
        if c.shape[0] == 0:
            return np.zeros((0, 2))
        h = s[:, 1]
        if _kernels.ENABLED and _kernels.stmp_centres is not None and c.shape[0] <= KERNEL_MAX_BATCH:
            return _kernels.stmp_centres(np.ascontiguousarray(c), np.ascontiguousarray(h), self.residual,
                                         *self._weights, STAGE_STEPS[1], STAGE_STEPS[2])
        return c[:, -1, :] + self.predict_normalised(normalise(c, h)) * h[:, None]

    def rollout(self, centres: np.ndarray, sizes: np.ndarray, steps: int) -> np.ndarray:
        """Autoregressive prediction (B, steps, 2): each prediction is appended to the history, sizes held fixed
        (as for a lost track, whose Kalman size does not change)."""
        if int(steps) < 1:
            raise ValueError(f"steps must be >= 1; got {steps}")
        c, s = _check_inputs(centres, sizes)
        hist = c.copy()
        out = np.empty((c.shape[0], int(steps), 2))
        for k in range(int(steps)):
            out[:, k] = self.predict(hist, s)
            hist = np.concatenate([hist[:, 1:], out[:, k : k + 1]], axis=1)
        return out

    def __repr__(self) -> str:
        data = self.card.get("data", {}).get("name", "?") if isinstance(self.card.get("data"), dict) else "?"
        return f"STMP(hidden={self.hidden}, stages={STAGE_STEPS}, data={data!r})"
