"""STMP evaluation: next-centre error on held-out ground truth and inference latency -> benchmarks/results/stmp.md.

Run from the repository root:

    python benchmarks/stmp_eval.py            # writes benchmarks/results/stmp.md

What it measures (paper §3.E; issue 3):

* **One-step-ahead centre error** on every 9-frame window (8 observed + 1 target) of the continuous pedestrian tracks
  (consider flag 1, class 1) of the MOT17 **val-half** ground truth (never seen in training: the shipped model is
  trained on the train half). Error = Euclidean distance between predicted and true centre, in pixels and divided by
  the box height of the last observed frame.
* **5- and 10-step autoregressive errors** on every 18-frame window (8 observed + 10 future): each predictor is rolled
  forward without observations (a lost track), box size held at the last observed size; the error at step k.
  The 1-step column of that table uses the same (18-frame) windows.
* Predictors: STMP (shipped ``mot17`` weights; ``uavdt`` weights as a cross-domain row); constant velocity from the
  last two centres (c7 + k (c7 - c6)); mean velocity over the 8 centres (c7 + k (c7 - c0) / 7), a stronger trivial
  reference; VACKF (``socialtrack_plugins.motion.VACKF``, run over the 8 observed boxes, then predicted k times)
  when that module exists; the host's linear Kalman filter (boxmot ``KalmanFilterXYAH``, same protocol) on a seeded
  subsample of windows, because it updates one window at a time.
* UAVDT **test** split (``M*_gt_whole.txt``, all vehicles): the same one-step / rollout errors for the ``uavdt`` and
  ``mot17`` weights and the trivial baselines.
* **Latency** of ``STMP.predict`` per call (numpy forward) at batch 1, 16, 256 on one thread, and, for comparison, the
  same network as a ``torch.nn.Module`` under ``torch.inference_mode`` (the decision record for the numpy forward).
"""
from __future__ import annotations

import os

for _v in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):  # one thread, set before numpy loads
    os.environ[_v] = "1"

import argparse
import datetime as _dt
import platform
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from socialtrack_plugins.social.stmp import STMP, build_module, normalise  # noqa: E402
from socialtrack_plugins.social.train import load_windows  # noqa: E402

H_MAX = 10


# ---------------------------------------------------------------------------------------------------------------
# predictors: (centres (N, 8, 2), sizes (N, 8, 2), steps) -> (N, steps, 2)
# ---------------------------------------------------------------------------------------------------------------
def constant_velocity(c, s, steps):
    v = c[:, -1] - c[:, -2]
    return c[:, -1][:, None] + np.arange(1, steps + 1)[None, :, None] * v[:, None]


def mean_velocity(c, s, steps):
    v = (c[:, -1] - c[:, 0]) / 7.0
    return c[:, -1][:, None] + np.arange(1, steps + 1)[None, :, None] * v[:, None]


def stmp_predictor(model: STMP, chunk: int = 4096):
    def run(c, s, steps):
        out = np.empty((len(c), steps, 2))
        for i in range(0, len(c), chunk):
            out[i : i + chunk] = model.rollout(c[i : i + chunk], s[i : i + chunk, -1], steps)
        return out

    return run


def _xyah(c, s):
    return np.stack([c[..., 0], c[..., 1], s[..., 0] / s[..., 1], s[..., 1]], axis=-1)


def host_kf(c, s, steps):
    """boxmot's linear KalmanFilterXYAH (the ByteTrack / BoT-SORT host filter), one window at a time."""
    from boxmot.motion.kalman_filters.xyah import KalmanFilterXYAH

    kf = KalmanFilterXYAH()
    z = _xyah(c, s)
    out = np.empty((len(c), steps, 2))
    for n in range(len(c)):
        mean, cov = kf.initiate(z[n, 0])
        for t in range(1, 8):
            mean, cov = kf.predict(mean, cov)
            mean, cov = kf.update(mean, cov, z[n, t])
        for k in range(steps):
            mean, cov = kf.predict(mean, cov)
            out[n, k] = mean[:2]
    return out


def vackf_predictor():
    try:
        from socialtrack_plugins.motion import VACKF
    except ImportError:
        return None

    def run(c, s, steps):
        kf = VACKF(measurement="xyah", adaptive=True)
        z = _xyah(c, s)
        init = [kf.initiate(z[n, 0]) for n in range(len(c))]
        means = np.stack([m for m, _ in init])
        covs = np.stack([p for _, p in init])
        for t in range(1, 8):
            means, covs = kf.multi_predict(means, covs)
            means, covs = kf.multi_update(means, covs, z[:, t])
        out = np.empty((len(c), steps, 2))
        for k in range(steps):
            means, covs = kf.multi_predict(means, covs)
            out[:, k] = means[:, :2]
        return out

    return run


# ---------------------------------------------------------------------------------------------------------------
def errors(pred, truth, h):
    """(N, K, 2) predictions, (N, K, 2) truth, (N,) heights -> pixel errors (N, K), relative errors (N, K)."""
    px = np.linalg.norm(pred - truth, axis=-1)
    return px, px / h[:, None]


def _fmt(x, nd=2):
    return f"{x:.{nd}f}"


def one_step_table(w, predictors, *, title_note=""):
    c, s = w.centres[:, :8], w.sizes[:, :8]
    truth = w.centres[:, 8:9]
    h = w.sizes[:, 7, 1]
    rows = []
    res = {}
    for name, fn in predictors:
        t0 = time.perf_counter()
        px, rel = errors(fn(c, s, 1), truth, h)
        res[name] = (px[:, 0], rel[:, 0])
        rows.append((name, px[:, 0], rel[:, 0], time.perf_counter() - t0))
    lines = [
        "| predictor | mean px | median px | RMSE px | mean err / h | median err / h | vs constant velocity (mean px) |",
        "|---|---|---|---|---|---|---|",
    ]
    cv = res.get("constant velocity (last 2 centres)")
    for name, px, rel, _ in rows:
        d = f"{100 * (1 - px.mean() / cv[0].mean()):.1f} % lower" if cv is not None and name != "constant velocity (last 2 centres)" else "—"
        if cv is not None and px.mean() > cv[0].mean() and name != "constant velocity (last 2 centres)":
            d = f"{100 * (px.mean() / cv[0].mean() - 1):.1f} % HIGHER"
        lines.append(
            f"| {name} | {_fmt(px.mean())} | {_fmt(np.median(px))} | {_fmt(np.sqrt((px**2).mean()))} | "
            f"{_fmt(rel.mean(), 4)} | {_fmt(np.median(rel), 4)} | {d} |"
        )
    return "\n".join(lines), res


def rollout_table(w, predictors, horizons=(1, 5, 10)):
    c, s = w.centres[:, :8], w.sizes[:, :8]
    truth = w.centres[:, 8 : 8 + H_MAX]
    h = w.sizes[:, 7, 1]
    head = "| predictor | " + " | ".join(f"{k}-step mean px | {k}-step mean err / h" for k in horizons) + " |"
    lines = [head, "|---|" + "---|---|" * len(horizons)]
    res = {}
    for name, fn in predictors:
        px, rel = errors(fn(c, s, H_MAX), truth, h)
        res[name] = (px, rel)
        cells = " | ".join(f"{_fmt(px[:, k - 1].mean())} | {_fmt(rel[:, k - 1].mean(), 4)}" for k in horizons)
        lines.append(f"| {name} | {cells} |")
    return "\n".join(lines), res


def per_sequence_table(w, res, names):
    seqs = np.array([w.track_names[t].split(":")[0] for t in w.track])
    lines = ["| sequence | windows | " + " | ".join(f"{n} mean px (err/h)" for n in names) + " |",
             "|---|---|" + "---|" * len(names)]
    for seq in sorted(set(seqs)):
        m = seqs == seq
        cells = " | ".join(f"{_fmt(res[n][0][m].mean())} ({_fmt(res[n][1][m].mean(), 4)})" for n in names)
        lines.append(f"| {seq} | {int(m.sum())} | {cells} |")
    return "\n".join(lines)


def latency(model: STMP, w, batches=(1, 16, 256), repeats=7, budget_s=1.0):
    import torch

    torch.set_num_threads(1)
    module = build_module(model.hidden, residual=model.residual)
    sd = STMP_STATE[0]
    module.load_state_dict(sd)
    module.eval()
    rng = np.random.default_rng(0)
    rows = []
    for b in batches:
        idx = rng.choice(len(w), b, replace=False)
        c = w.centres[idx, :8].copy()
        s = w.sizes[idx, 7].copy()

        def np_call():
            model.predict(c, s)

        def torch_call():
            with torch.inference_mode():
                f = torch.as_tensor(normalise(c, s[:, 1]), dtype=torch.float32)
                _ = c[:, -1] + module(f).numpy() * s[:, 1:2]

        res = []
        for fn in (np_call, torch_call):
            for _ in range(20):
                fn()
            t0 = time.perf_counter()
            n = 0
            while time.perf_counter() - t0 < 0.2:
                fn()
                n += 1
            n = max(10, int(n * budget_s / 0.2 / repeats))
            per = []
            for _ in range(repeats):
                t0 = time.perf_counter()
                for _ in range(n):
                    fn()
                per.append((time.perf_counter() - t0) / n * 1e3)
            res.append((min(per), float(np.median(per))))
        rows.append((b, res[0], res[1]))
    lines = [f"Load average when the latency runs ended: {os.getloadavg()[0]:.2f} (2-core machine shared by several "
             "engineers; per-op overhead dominates at these sizes, so the figures scale with the load).", "",
             "| batch | STMP.predict (numpy) min / median ms per call | same net, torch nn.Module + inference_mode, min / median ms |",
             "|---|---|---|"]
    for b, a, t in rows:
        lines.append(f"| {b} | {a[0]:.3f} / {a[1]:.3f} | {t[0]:.3f} / {t[1]:.3f} |")
    return "\n".join(lines), rows


STMP_STATE: list = []


def _machine() -> str:
    from socialtrack_plugins.provenance import cpu_model

    cpu = cpu_model()
    load = os.getloadavg() if hasattr(os, "getloadavg") else ("?",)
    return f"{platform.system()} {platform.machine()}, {cpu}, {os.cpu_count()} logical CPUs, load average at start {load[0]:.2f}"


def _commit() -> str:
    try:
        head = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True, cwd=ROOT).stdout.strip()
        dirty = subprocess.run(["git", "status", "--porcelain", "--", "socialtrack_plugins/social/stmp.py",
                                "socialtrack_plugins/weights", "benchmarks/stmp_eval.py"],
                               capture_output=True, text=True, cwd=ROOT).stdout.strip()
        return head + (" (+ uncommitted changes to the STMP files)" if dirty else "")
    except Exception:
        return "unknown"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--mot17-val", default="../shared/data/MOT17/val_half")
    ap.add_argument("--uavdt-gt", default="../shared/data/UAVDT/UAV-benchmark-MOTD_v1.0/GT")
    ap.add_argument("--uavdt-test", default="../shared/data/UAVDT/test.txt")
    ap.add_argument("--out", default="benchmarks/results/stmp.md")
    ap.add_argument("--mot17-weights", default="mot17", help="STMP.pretrained name or .pt path")
    ap.add_argument("--uavdt-weights", default="uavdt", help="STMP.pretrained name or .pt path")
    ap.add_argument("--ablation", action="append", default=[], metavar="NAME=PT",
                    help="extra MOT17 checkpoints (with cards) for the training-recipe ablation table")
    ap.add_argument("--uavdt-ablation", action="append", default=[], metavar="NAME=PT",
                    help="extra UAVDT checkpoints (with cards) added as rows of the UAVDT tables")
    ap.add_argument("--no-kf", action="store_true", help="skip the (slow, per-window) host Kalman filter table")
    ap.add_argument("--kf-windows", type=int, default=2000, help="windows for the host Kalman filter table")
    args = ap.parse_args(argv)
    t_start = time.perf_counter()
    machine = _machine()
    import torch

    torch.set_num_threads(1)
    m17 = STMP.pretrained(args.mot17_weights)
    mu = STMP.pretrained(args.uavdt_weights)
    p17 = ROOT / "socialtrack_plugins/weights/stmp_mot17.pt" if args.mot17_weights == "mot17" else Path(args.mot17_weights)
    ck = torch.load(p17, map_location="cpu", weights_only=True)
    STMP_STATE.append(ck["state_dict"])

    w9 = load_windows(args.mot17_val, "mot17", "all", length=9)
    w18 = load_windows(args.mot17_val, "mot17", "all", length=8 + H_MAX)
    preds = [
        ("STMP mot17 weights", stmp_predictor(m17)),
        ("STMP uavdt weights (cross-domain)", stmp_predictor(mu)),
        ("constant velocity (last 2 centres)", constant_velocity),
        ("mean velocity over the 8 centres", mean_velocity),
    ]
    vk = vackf_predictor()
    vackf_note = "VACKF: `socialtrack_plugins.motion.VACKF` is not importable at this commit, so it has no row."
    if vk is not None:
        preds.append(("VACKF (xyah, adaptive)", vk))
        vackf_note = "VACKF row: `VACKF(measurement='xyah', adaptive=True)`, initiate on frame 0, predict+update frames 1-7."
    t1, res = one_step_table(w9, preds)
    seq_names = ["STMP mot17 weights", "constant velocity (last 2 centres)"]
    tseq = per_sequence_table(w9, res, seq_names)
    t2, roll = rollout_table(w18, preds)

    # the host's linear KF runs one window at a time (boxmot has no batched update): a seeded subsample
    kf_section = ""
    if not args.no_kf:
        rng = np.random.default_rng(0)
        sub = w18.subset(np.sort(rng.choice(len(w18), min(args.kf_windows, len(w18)), replace=False)))
        kpreds = [p for p in preds if p[0] in ("STMP mot17 weights", "constant velocity (last 2 centres)",
                                                "VACKF (xyah, adaptive)")]
        kpreds.append(("host linear KF (boxmot KalmanFilterXYAH)", host_kf))
        kf_section = (
            f"### Against the host's linear Kalman filter (seeded subsample of {len(sub)} of the 18-frame windows)\n\n"
            "boxmot's `KalmanFilterXYAH` (the ByteTrack / BoT-SORT filter) is initiated on frame 0, predicted and "
            "updated on frames 1-7, then predicted; it updates one window at a time, hence the subsample.\n\n"
            + rollout_table(sub, kpreds)[0] + "\n"
        )

    # UAVDT test
    uavdt = ""
    if Path(args.uavdt_gt).is_dir() and Path(args.uavdt_test).is_file():
        u9 = load_windows(args.uavdt_gt, "uavdt", "all", args.uavdt_test, length=9)
        u18 = load_windows(args.uavdt_gt, "uavdt", "all", args.uavdt_test, length=8 + H_MAX)
        upreds = [
            ("STMP uavdt weights", stmp_predictor(mu)),
            ("STMP mot17 weights (cross-domain)", stmp_predictor(m17)),
            ("constant velocity (last 2 centres)", constant_velocity),
            ("mean velocity over the 8 centres", mean_velocity),
        ]
        for spec in args.uavdt_ablation:
            name, path = spec.split("=", 1)
            upreds.append((name, stmp_predictor(STMP.pretrained(path))))
        u1, _ = one_step_table(u9, upreds)
        u2, _ = rollout_table(u18, upreds)
        uavdt = (
            f"## UAVDT test split (20 sequences of `{args.uavdt_test}`, `M*_gt_whole.txt`, all vehicles)\n\n"
            f"One step: {len(u9)} windows of 9 frames. Rollout: {len(u18)} windows of 18 frames.\n\n{u1}\n\n{u2}\n"
        )

    tl, lat = latency(m17, w9)
    b16 = [r for r in lat if r[0] == 16][0][1]
    cv_px = res["constant velocity (last 2 centres)"][0].mean()
    st_px = res["STMP mot17 weights"][0].mean()
    cv_rel = res["constant velocity (last 2 centres)"][1].mean()
    st_rel = res["STMP mot17 weights"][1].mean()
    def rel_change(a, b):
        return f"{100 * (1 - a / b):.1f} % lower" if a < b else f"{100 * (a / b - 1):.1f} % HIGHER"

    st_rmse = np.sqrt((res["STMP mot17 weights"][0] ** 2).mean())
    cv_rmse = np.sqrt((res["constant velocity (last 2 centres)"][0] ** 2).mean())
    r_st, r_cv = roll["STMP mot17 weights"], roll["constant velocity (last 2 centres)"]
    verdict = (
        "STMP (mot17 weights) against constant velocity on the MOT17 val half, one step: mean error "
        f"{st_px:.3f} vs {cv_px:.3f} px ({rel_change(st_px, cv_px)}), mean error / box height {st_rel:.5f} vs "
        f"{cv_rel:.5f} ({rel_change(st_rel, cv_rel)}), RMSE {st_rmse:.2f} vs {cv_rmse:.2f} px "
        f"({rel_change(st_rmse, cv_rmse)}); rolled forward, 5 steps {r_st[0][:, 4].mean():.2f} vs "
        f"{r_cv[0][:, 4].mean():.2f} px ({rel_change(r_st[0][:, 4].mean(), r_cv[0][:, 4].mean())}), 10 steps "
        f"{r_st[0][:, 9].mean():.2f} vs {r_cv[0][:, 9].mean():.2f} px "
        f"({rel_change(r_st[0][:, 9].mean(), r_cv[0][:, 9].mean())})."
    )

    # training-recipe ablation: extra checkpoints (not shipped), same windows
    abl = ""
    if args.ablation:
        arows = ["| model | train-stmp options that differ from the shipped run | held-out (train-half) val MSE | "
                 "1-step mean px | 1-step mean err / h | 1-step RMSE px | 10-step mean px | 10-step mean err / h |",
                 "|---|---|---|---|---|---|---|---|"]
        ship_opts = {o.strip() for o in m17.card.get("command", "").split("--")[1:]}
        for name, fn_model in [("shipped stmp_mot17", m17)] + [
            (spec.split("=", 1)[0], STMP.pretrained(spec.split("=", 1)[1])) for spec in args.ablation
        ]:
            opts = {o.strip() for o in fn_model.card.get("command", "").split("--")[1:]}
            diff = sorted(o.strip() for o in opts - ship_opts if not o.startswith(("out ", "gt ")))
            p1 = stmp_predictor(fn_model)(w9.centres[:, :8], w9.sizes[:, :8], 1)[:, 0]
            e1 = np.linalg.norm(p1 - w9.centres[:, 8], axis=1)
            p10 = stmp_predictor(fn_model)(w18.centres[:, :8], w18.sizes[:, :8], H_MAX)[:, 9]
            e10 = np.linalg.norm(p10 - w18.centres[:, 8 + H_MAX - 1], axis=1)
            arows.append(
                f"| {name} | {', '.join('--' + d for d in diff) or '—'} | "
                f"{fn_model.card.get('results', {}).get('final_val_loss', float('nan')):.6f} | {e1.mean():.3f} | "
                f"{(e1 / w9.sizes[:, 7, 1]).mean():.5f} | {np.sqrt((e1 ** 2).mean()):.2f} | {e10.mean():.2f} | "
                f"{(e10 / w18.sizes[:, 7, 1]).mean():.4f} |"
            )
        abl = (
            "## Training-recipe ablation (MOT17 val half; checkpoints not shipped)\n\n"
            "Each row is a `socialtrack train-stmp` run on the MOT17 train half that differs from the shipped one only "
            "in the options listed (its card's `command`). The held-out loss is on that run's own validation tracks "
            "(for `--window-stride 4` a different, 4x smaller set). Constant velocity: "
            f"{cv_px:.3f} px, {cv_rel:.5f} err / h, RMSE {cv_rmse:.2f} px at 1 step; "
            f"{r_cv[0][:, 9].mean():.2f} px at 10 steps.\n\n" + "\n".join(arows) + "\n"
        )
    import shlex

    cmd = "python benchmarks/stmp_eval.py " + shlex.join(list(argv if argv is not None else sys.argv[1:]))
    md = f"""# STMP: next-centre prediction error and latency

Generated by `{cmd}` (from the repository root) on {_dt.datetime.now(_dt.timezone.utc).strftime('%Y-%m-%d %H:%M UTC')}.
Code commit: {_commit()}. Machine: {machine}. numpy {np.__version__}, torch {torch.__version__}, one thread
(OMP/OPENBLAS/MKL_NUM_THREADS=1, torch.set_num_threads(1)). Run time {time.perf_counter() - t_start:.0f} s.

Weights: `stmp_mot17` sha256 {m17.card['sha256'][:16]}… (trained on the MOT17 train half), `stmp_uavdt` sha256
{mu.card['sha256'][:16]}… (UAVDT train split). See `socialtrack_plugins/weights/*.json`.

**{verdict}**

Latency at batch 16: {b16[0]:.3f} ms min / {b16[1]:.3f} ms median per call (target <= 0.3 ms).

## MOT17 val half, one step ahead

Ground truth `{args.mot17_val}`: pedestrians (consider flag 1, class 1), continuous tracks (a missing frame breaks a
track), every 9-frame window, stride 1: {len(w9)} windows from {len(w9.track_names)} tracks. Error = |predicted -
true centre| in pixels, and divided by the height of the last observed box. Frames are at the native rate
(30 fps except MOT17-05 at 14 fps); MOT17-05 is 640x480, the rest 1920x1080.
{vackf_note}

{t1}

Per sequence, mean px (mean err / h):

{tseq}

## MOT17 val half, autoregressive rollout (lost track)

Every 18-frame window (8 observed + 10 future): {len(w18)} windows. Each predictor runs without observations after
frame 8 (STMP feeds its own predictions back into its 8-frame history, box size held); error at step k.

{t2}

{kf_section}
{abl}
{uavdt}
## Latency (`STMP.predict`, MOT17 weights, hidden {m17.hidden})

Per call, including input checks and normalisation; 7 repeats of ~1 s each, min and median of the repeats.
Inputs are real val-half windows.

{tl}

Notes
* The ground truth of MOT17 is partly interpolated by the annotators (occluded stretches are linear), which favours
  constant-velocity-like predictors; errors on detections would be larger for every predictor.
* All predictors here see exact GT centres; the tracker feeds STMP the Kalman-filtered centres of its history.
* The shipped models are trained with Eq. 10's MSE. The Euclidean-loss rows show the trade-off: better typical
  (1-step mean / median) error, worse 10-step rollouts; MSE was kept because it is the paper's recipe and lost tracks
  roll the predictor forward. Selecting between them on these val-half numbers would be tuning on the evaluation set.
"""
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(md, encoding="utf-8")
    print(md)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
