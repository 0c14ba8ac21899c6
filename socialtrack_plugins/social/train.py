"""``socialtrack train-stmp``: train the STMP cascade LSTM on ground-truth tracks (paper §3.E).

Recipe (paper §3.E): every continuous ground-truth track is cut into 9-frame windows (8 input centres, the 9th the
target); MSE loss (Eq. 10), Adam with initial learning rate 0.01, cosine annealing, 100 epochs. Here:

* **continuous** = consecutive frames of one track id; a missing frame breaks the track into two segments.
  MOT17: only rows with consider flag 1 and class 1 (pedestrians) are used. UAVDT: every vehicle of
  ``M*_gt_whole.txt`` (car, truck, bus), or of ``M*_gt.txt`` when no ``_gt_whole`` file exists.
* windows overlap (stride 1), as "crop them into continuous 9-frame sequences" reads.
* the MSE is taken in STMP's normalised space (offsets from the last input centre divided by its box height; see
  ``stmp.py``): loss = mean over windows of (dx^2 + dy^2), unit box-heights^2. Eq. 10 does not say in which units;
  pixels would let 1080p sequences dominate and tie the model to one resolution.
* a validation part is held out **from the training data**: whole tracks, drawn with the seed, until at least
  ``--val-fraction`` (10 %) of the windows are held out. The model card records its loss; it is not used to pick an
  epoch (the weights written are those after the last epoch).
* cosine annealing steps once per epoch (``CosineAnnealingLR(T_max=epochs)``, eta_min 0).

Our additions and deviations (each recorded in the card; why each was chosen, with the measurements and
training times: docs/stmp.md):

* ``--augment mirror`` (default): a random half of every batch is mirrored left-right.
* residual output (``--no-residual`` turns it off): see ``stmp.py``.
* batch size (the paper gives none): 256 for MOT17; 1024 plus ``--window-stride 4`` (every 4th window of a track)
  for UAVDT.
* ``--loss euclidean`` (not the default): mean Euclidean error instead of Eq. 10's MSE.

Writes ``--out`` (a ``.pt``, loadable with ``torch.load(weights_only=True)``; default ``stmp_<format>.pt`` in a fresh
``runs/train-stmp/expN`` under the current directory) and the model card next to it (same path, ``.json``): data,
split, windows, epochs, final train and validation loss, sha256, date, command. Existing weights or card are replaced
only with ``--exist-ok``; the output path and the ground truth are checked before training starts.
"""
from __future__ import annotations

import argparse
import datetime as _dt
import json
import platform
import subprocess
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Sequence

import numpy as np

from socialtrack_plugins.cmdline import (
    RUNS,
    check_out_file,
    fresh_run_dir,
    non_negative_int,
    positive_int,
    user_input,
)
from socialtrack_plugins.data.mot import read_gt, read_seqinfo, split_half

from .stmp import (
    HISTORY_LENGTH,
    IN_FEATURES,
    NORMALISER,
    STAGE_STEPS,
    build_module,
    checkpoint_dict,
    normalise,
    sha256_file,
)

WINDOW = HISTORY_LENGTH + 1
FORMATS = ("mot17", "uavdt")
SPLITS = ("train_half", "all")


# ---------------------------------------------------------------------------------------------------------------
# data: ground truth -> continuous segments -> windows
# ---------------------------------------------------------------------------------------------------------------
@dataclass
class Windows:
    """Overlapping windows of ``length`` consecutive frames of one track."""

    centres: np.ndarray  # (N, length, 2) box centres, pixels
    sizes: np.ndarray  # (N, length, 2) [w, h], pixels
    track: np.ndarray  # (N,) int index into ``track_names``
    track_names: list  # "SEQ:id"
    segments: int  # number of continuous segments that gave at least one window

    def __len__(self) -> int:
        return len(self.track)

    def subset(self, mask: np.ndarray) -> "Windows":
        return Windows(self.centres[mask], self.sizes[mask], self.track[mask], self.track_names, self.segments)


def _read_list(spec: str) -> list[str]:
    p = Path(spec)
    if p.is_file():
        names = [ln.strip() for ln in p.read_text(encoding="utf-8").splitlines()]
    else:
        names = [s.strip() for s in spec.split(",")]
    names = [n for n in names if n and not n.startswith("#")]
    if not names:
        raise ValueError(f"--sequences {spec!r} names no sequence")
    return names


def sequence_files(gt: str | Path, fmt: str, sequences: str | None = None) -> list[tuple[str, Path, int | None]]:
    """(name, gt file, sequence length or None) for each sequence of a ground-truth folder."""
    gt = Path(gt)
    if fmt not in FORMATS:
        raise ValueError(f"format must be one of {FORMATS}; got {fmt!r}")
    if not gt.is_dir():
        raise FileNotFoundError(f"ground-truth folder not found: {gt}")
    wanted = _read_list(sequences) if sequences else None
    out = []
    if fmt == "mot17":
        names = wanted or sorted(d.name for d in gt.iterdir() if (d / "gt" / "gt.txt").is_file())
        for name in names:
            f = gt / name / "gt" / "gt.txt"
            if not f.is_file():
                raise FileNotFoundError(f"MOT17 sequence {name}: {f} not found")
            length = read_seqinfo(gt / name).length if (gt / name / "seqinfo.ini").is_file() else None
            out.append((name, f, length))
    else:
        if wanted is None:
            raise ValueError(
                "--sequences is required for --format uavdt (e.g. ../shared/data/UAVDT/train.txt), so that the test "
                "split is never trained on by accident"
            )
        for name in wanted:
            f = gt / f"{name}_gt_whole.txt"
            if not f.is_file():
                f = gt / f"{name}_gt.txt"
            if not f.is_file():
                raise FileNotFoundError(f"UAVDT sequence {name}: neither {name}_gt_whole.txt nor {name}_gt.txt in {gt}")
            out.append((name, f, None))
    if not out:
        raise ValueError(f"no {fmt} ground-truth files found in {gt}")
    return out


def load_windows(
    gt: str | Path, fmt: str, split: str, sequences: str | None = None, length: int = WINDOW, stride: int = 1
) -> Windows:
    """All ``length``-frame windows of the continuous tracks of a ground-truth folder (see the module docstring).

    ``stride`` > 1 keeps every stride-th window of each continuous segment (starting with its first)."""
    if int(stride) < 1:
        raise ValueError(f"stride must be >= 1; got {stride}")
    if split not in SPLITS:
        raise ValueError(f"split must be one of {SPLITS}; got {split!r}")
    cs, ss, ts, names = [], [], [], []
    n_segments = 0
    for name, path, seq_len in sequence_files(gt, fmt, sequences):
        rows = read_gt(path, pedestrians_only=(fmt == "mot17"))
        if split == "train_half":
            n = seq_len if seq_len is not None else int(rows[:, 0].max()) if len(rows) else 0
            rows = split_half(rows, n, "train_half")
        rows = rows[(rows[:, 4] > 0) & (rows[:, 5] > 0)]
        if not len(rows):
            continue
        order = np.lexsort((rows[:, 0], rows[:, 1]))
        rows = rows[order]
        frame, tid = rows[:, 0].astype(np.int64), rows[:, 1].astype(np.int64)
        brk = np.r_[True, (tid[1:] != tid[:-1]) | (frame[1:] != frame[:-1] + 1)]
        seg_start = np.flatnonzero(brk)
        seg_end = np.r_[seg_start[1:], len(rows)]
        keep = seg_end - seg_start >= length
        n_segments += int(keep.sum())
        starts = [np.arange(a, b - length + 1, int(stride)) for a, b in zip(seg_start[keep], seg_end[keep])]
        if not starts:
            continue
        starts = np.concatenate(starts)
        idx = starts[:, None] + np.arange(length)[None, :]
        centre = rows[:, 2:4] + 0.5 * rows[:, 4:6]
        cs.append(centre[idx])
        ss.append(rows[:, 4:6][idx])
        uniq, inv = np.unique(tid[starts], return_inverse=True)
        ts.append(inv + len(names))
        names.extend(f"{name}:{u}" for u in uniq)
    if not cs:
        raise ValueError(f"no track of {length} consecutive frames in {gt} ({fmt}, {split})")
    return Windows(np.concatenate(cs), np.concatenate(ss), np.concatenate(ts), names, n_segments)


def split_by_track(w: Windows, val_fraction: float, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """Boolean masks (train, val): whole tracks, in a seeded random order, go to val until >= val_fraction of windows."""
    if not 0.0 <= val_fraction < 1.0:
        raise ValueError(f"val_fraction must be in [0, 1); got {val_fraction}")
    counts = np.bincount(w.track, minlength=len(w.track_names))
    order = np.random.default_rng(seed).permutation(len(counts))
    need = val_fraction * len(w)
    cum = np.cumsum(counts[order])
    n_val_tracks = int(np.searchsorted(cum, need)) + 1 if need > 0 else 0
    val_tracks = np.zeros(len(counts), dtype=bool)
    val_tracks[order[:n_val_tracks]] = True
    val = val_tracks[w.track]
    if val.all():
        raise ValueError("validation split took every window; lower --val-fraction or add data")
    return ~val, val


def to_training_arrays(w: Windows) -> tuple[np.ndarray, np.ndarray]:
    """Windows -> (X (N, 8, 4) normalised inputs, Y (N, 2) normalised targets (c_8 - c_7) / h_7)."""
    c_in = w.centres[:, :HISTORY_LENGTH]
    h = w.sizes[:, HISTORY_LENGTH - 1, 1]
    x = normalise(c_in, h)
    y = (w.centres[:, HISTORY_LENGTH] - w.centres[:, HISTORY_LENGTH - 1]) / h[:, None]
    return x, y


# ---------------------------------------------------------------------------------------------------------------
# training
# ---------------------------------------------------------------------------------------------------------------
def _git_commit() -> str | None:
    try:
        return subprocess.run(
            ["git", "rev-parse", "HEAD"], capture_output=True, text=True, check=True, timeout=5,
            cwd=Path(__file__).resolve().parent,
        ).stdout.strip()
    except Exception:
        return None


def _command_line(args: argparse.Namespace) -> str:
    parts = ["socialtrack", "train-stmp", "--gt", str(args.gt), "--format", args.format, "--split", args.split]
    if args.sequences:
        parts += ["--sequences", str(args.sequences)]
    parts += ["--out", str(args.out), "--epochs", str(args.epochs), "--batch-size", str(args.batch_size),
              "--lr", str(args.lr), "--hidden", str(args.hidden), "--seed", str(args.seed),
              "--val-fraction", str(args.val_fraction), "--threads", str(args.threads)]
    if args.no_residual:
        parts += ["--no-residual"]
    parts += ["--augment", args.augment, "--loss", args.loss]
    if args.window_stride != 1:
        parts += ["--window-stride", str(args.window_stride)]
    if args.max_windows:
        parts += ["--max-windows", str(args.max_windows)]
    return " ".join(parts)


def train(args: argparse.Namespace) -> dict:
    """Run training as configured by the parsed ``train-stmp`` arguments; returns the model card."""
    import torch
    from tqdm import tqdm

    with user_input():  # arguments and training data, before any training
        if args.epochs < 1 or args.batch_size < 1 or not args.lr > 0 or args.hidden < 1:
            raise ValueError("epochs, batch-size and hidden must be >= 1 and lr > 0")
        out = Path(args.out)
        if out.suffix != ".pt":
            raise ValueError(f"--out must end in .pt; got {out}")
        w = load_windows(args.gt, args.format, args.split, args.sequences, stride=args.window_stride)
        if args.max_windows and len(w) > args.max_windows:  # for quick tests: a seeded subset
            pick = np.sort(np.random.default_rng(args.seed).choice(len(w), args.max_windows, replace=False))
            w = w.subset(pick)
        tr_mask, va_mask = split_by_track(w, args.val_fraction, args.seed)
    torch.set_num_threads(int(args.threads))
    torch.manual_seed(args.seed)
    t_start = time.perf_counter()
    commit = _git_commit()  # at the start, so a later commit during a long run is not recorded

    x_all, y_all = to_training_arrays(w)
    xt = torch.as_tensor(x_all[tr_mask], dtype=torch.float32)
    yt = torch.as_tensor(y_all[tr_mask], dtype=torch.float32)
    xv = torch.as_tensor(x_all[va_mask], dtype=torch.float32)
    yv = torch.as_tensor(y_all[va_mask], dtype=torch.float32)

    model = build_module(args.hidden, residual=not args.no_residual)
    opt = torch.optim.Adam(model.parameters(), lr=args.lr)
    sched = torch.optim.lr_scheduler.CosineAnnealingLR(opt, T_max=args.epochs)
    gen = torch.Generator().manual_seed(args.seed)

    def loss_fn(pred, target):  # Eq. 10: mean over windows of squared Euclidean error (normalised units)
        if args.loss == "euclidean":
            return torch.sqrt(((pred - target) ** 2).sum(dim=1) + 1e-12).mean()
        return ((pred - target) ** 2).sum(dim=1).mean()

    @torch.inference_mode()
    def evaluate(x, y) -> float:
        if len(x) == 0:
            return float("nan")
        model.eval()
        tot = 0.0
        for i in range(0, len(x), 8192):
            tot += float(((model(x[i : i + 8192]) - y[i : i + 8192]) ** 2).sum())
        model.train()
        return tot / len(x)

    initial_train = evaluate(xt, yt)
    history = []
    bar = tqdm(range(args.epochs), desc="train-stmp", unit="epoch", disable=args.quiet)
    n = len(xt)
    for epoch in bar:
        perm = torch.randperm(n, generator=gen)
        tot, seen = 0.0, 0
        for i in range(0, n, args.batch_size):
            idx = perm[i : i + args.batch_size]
            xb, yb = xt[idx], yt[idx]
            if args.augment == "mirror":  # left-right mirror of a random half: x -> -x in inputs and target
                flip = torch.rand(len(idx), generator=gen) < 0.5
                sign = torch.ones(len(idx), 1, 2)
                sign[flip, 0, 0] = -1.0
                xb = xb * sign.repeat(1, 1, 2)
                yb = yb * sign[:, 0]
            pred = model(xb)
            loss = loss_fn(pred, yb)
            opt.zero_grad(set_to_none=True)
            loss.backward()
            opt.step()
            mse = loss.detach() if args.loss == "mse" else ((pred.detach() - yb) ** 2).sum(dim=1).mean()
            tot += float(mse) * len(idx)
            seen += len(idx)
        sched.step()
        val = evaluate(xv, yv)
        history.append({"epoch": epoch + 1, "train_loss": tot / seen, "val_loss": val})
        bar.set_postfix(train=f"{tot / seen:.5f}", val=f"{val:.5f}")
    bar.close()

    final_train = evaluate(xt, yt)
    final_val = evaluate(xv, yv)
    # constant velocity in the same space: the predicted offset is the last difference (features 2:4 at t = 7)
    cv_val = float(np.mean(np.sum((x_all[va_mask][:, -1, 2:4] - y_all[va_mask]) ** 2, axis=1))) if va_mask.any() else None
    cv_train = float(np.mean(np.sum((x_all[tr_mask][:, -1, 2:4] - y_all[tr_mask]) ** 2, axis=1)))
    best = min(history, key=lambda r: r["val_loss"]) if va_mask.any() else None

    out.parent.mkdir(parents=True, exist_ok=True)
    torch.save(checkpoint_dict(model), out)
    n_params = sum(p.numel() for p in model.parameters())
    card = {
        "name": out.stem,
        "model": "STMP cascade LSTM (paper §3.E)",
        "architecture": {
            "hidden": int(args.hidden),
            "stage_steps": list(STAGE_STEPS),
            "stages": "LSTM over 8 steps -> LSTM over its last 4 outputs -> LSTM over its last 2 outputs "
            "-> FC(hidden, hidden) + ReLU -> FC(hidden, 2)",
            "in_features": IN_FEATURES,
            "history_length": HISTORY_LENGTH,
            "normaliser": NORMALISER,
            "parameters": int(n_params),
        },
        "data": {
            "format": args.format,
            "gt": str(args.gt),
            "split": args.split,
            "sequences": sorted({t.split(":")[0] for t in w.track_names}),
            "selection": "consider flag 1, class 1 (pedestrians)" if args.format == "mot17"
            else "all vehicles (car, truck, bus) of M*_gt_whole.txt",
            "continuity": "consecutive frames of one id; a missing frame breaks the track",
            "window": f"{WINDOW} consecutive frames, window stride {args.window_stride}: 8 inputs, the 9th is the target",
        },
        "windows": {
            "total": int(len(w)),
            "train": int(tr_mask.sum()),
            "val": int(va_mask.sum()),
            "tracks_train": int(len(np.unique(w.track[tr_mask]))),
            "tracks_val": int(len(np.unique(w.track[va_mask]))),
            "segments": int(w.segments),
            "validation": f"whole tracks held out of the training data, seeded, >= {args.val_fraction:.0%} of windows",
        },
        "training": {
            "epochs": int(args.epochs),
            "batch_size": int(args.batch_size),
            "optimizer": "Adam",
            "lr": float(args.lr),
            "schedule": "CosineAnnealingLR(T_max=epochs), stepped per epoch",
            "loss": "MSE, Eq. 10: mean over windows of dx^2 + dy^2, in normalised units (box heights^2)"
            if args.loss == "mse" else "Euclidean: mean over windows of sqrt(dx^2 + dy^2), normalised units (NOT Eq. 10)",
            "output": "residual: correction added to constant velocity" if not args.no_residual else "offset",
            "augment": "left-right mirror of a random half of each batch" if args.augment == "mirror" else "none",
            "seed": int(args.seed),
            "threads": int(args.threads),
            "wall_time_s": round(time.perf_counter() - t_start, 1),
            "torch": torch.__version__,
            "machine": f"{platform.machine()} {platform.processor() or ''}".strip(),
        },
        "results": {
            "initial_train_loss": initial_train,
            "final_train_loss": final_train,
            "final_val_loss": final_val,
            "last_epoch_mean_train_loss": history[-1]["train_loss"],
            "best_val_loss": best["val_loss"] if best else None,
            "best_val_epoch": best["epoch"] if best else None,
            "constant_velocity_train_loss": cv_train,
            "constant_velocity_val_loss": cv_val,
            "loss_units": "all losses here are the MSE of Eq. 10 in normalised units: (pixel error / box height of the "
            "last input frame)^2, summed over x and y (also when training used --loss euclidean)",
            "history": history,
        },
        "sha256": sha256_file(out),
        "size_bytes": out.stat().st_size,
        "date": _dt.datetime.now(_dt.timezone.utc).strftime("%Y-%m-%dT%H:%M:%SZ"),
        "command": _command_line(args),
        "code_commit": commit,
        "licence": "weights derived from the ground truth named under data; see weights/README.md",
    }
    out.with_suffix(".json").write_text(json.dumps(card, indent=2) + "\n", encoding="utf-8")
    return card


def _run(args: argparse.Namespace) -> int:
    fresh = None
    with user_input():
        if args.out is not None:
            check_out_file(args.out, ".pt", companions=(".json",), exist_ok=args.exist_ok)
        sequence_files(args.gt, args.format, args.sequences)  # the ground truth exists, before the run folder
    if args.out is None:
        fresh = fresh_run_dir(RUNS / "train-stmp")
        args.out = str(fresh / f"stmp_{args.format}.pt")
    try:
        card = train(args)
    except BaseException:
        if fresh is not None and not any(fresh.iterdir()):  # an interrupted or refused run leaves no empty folder
            fresh.rmdir()
        raise
    r = card["results"]
    print(
        f"wrote {args.out} ({card['size_bytes']} bytes) and {Path(args.out).with_suffix('.json')}: "
        f"{card['windows']['train']} train / {card['windows']['val']} val windows, {card['training']['epochs']} epochs, "
        f"train loss {r['final_train_loss']:.5f}, val loss {r['final_val_loss']:.5f} "
        f"(constant velocity: val {r['constant_velocity_val_loss']}), {card['training']['wall_time_s']} s"
    )
    return 0


def register(subparsers) -> argparse.ArgumentParser:
    p = subparsers.add_parser(
        "train-stmp",
        help="train the STMP cascade LSTM on ground-truth tracks",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("--gt", required=True, help="MOT17: folder of SEQ/gt/gt.txt (+ seqinfo.ini); UAVDT: the GT folder")
    p.add_argument("--format", required=True, choices=FORMATS)
    p.add_argument("--split", default="all", choices=SPLITS,
                   help="train_half: frames 1..N//2+1 of each sequence; all: every frame (default)")
    p.add_argument("--sequences", default=None,
                   help="a file with one sequence name per line, or a comma list (required for uavdt)")
    p.add_argument("--out", default=None, help="weights path (.pt); the card is written next to it (.json) "
                                               "(default: stmp_<format>.pt in a fresh runs/train-stmp/expN)")
    p.add_argument("--exist-ok", action="store_true", help="replace existing --out weights and card")
    p.add_argument("--epochs", type=positive_int, default=100, help="paper: 100")
    p.add_argument("--lr", type=float, default=0.01, help="Adam initial learning rate; paper: 0.01")
    p.add_argument("--batch-size", type=positive_int, default=256, help="not given by the paper (default 256)")
    p.add_argument("--hidden", type=positive_int, default=32, help="LSTM / FC width (default 32)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--val-fraction", type=float, default=0.1, help="windows held out by whole tracks (default 0.1)")
    p.add_argument("--threads", type=positive_int, default=1, help="torch CPU threads (default 1)")
    p.add_argument("--no-residual", action="store_true", help="predict the offset directly, not a correction to constant velocity")
    p.add_argument("--augment", default="mirror", choices=("mirror", "none"), help="training augmentation (default mirror)")
    p.add_argument("--loss", default="mse", choices=("mse", "euclidean"), help="mse = Eq. 10 (default)")
    p.add_argument("--window-stride", type=positive_int, default=1,
                   help="keep every n-th 9-frame window of each track (default 1 = all, the paper's recipe)")
    p.add_argument("--max-windows", type=non_negative_int, default=0, help="train on a seeded subset of this many windows (tests)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=_run)
    return p


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="socialtrack")
    sub = parser.add_subparsers(dest="command")
    register(sub)
    args = parser.parse_args(["train-stmp", *(argv or [])])
    return args.func(args)
