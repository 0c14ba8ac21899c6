"""SOFEPNet evidence table: DED vs plain FPN on the same backbone (params, GFLOPs at 1024x544, CPU latency,
mAP from equal training budgets on the seeded synthetic small-object set), written to
``benchmarks/results/sofepnet.md`` (+ ``.json``).

Produce the two training runs first (same data, seed, epochs, batch; only ``--neck`` differs), e.g.::

    socialtrack detector synth --out SYN --train 800 --val 200 --imgsz 256 --seed 0
    nice -n 10 socialtrack detector train --data SYN/data.yaml --neck ded --size n --epochs 4 --batch 8 \
        --imgsz 256 --warmup-iters 50 --val-every 1 --seed 0 --threads 1 --out RUNS/final_ded
    (same with --neck fpn --out RUNS/final_fpn)

then::

    python benchmarks/sofepnet_eval.py --data SYN/data.yaml --ded-run RUNS/final_ded --fpn-run RUNS/final_fpn

The script re-evaluates each run's final EMA checkpoint (``last.pt``) on the full validation split, so the mAP
figures come from the checkpoint, not from the training log (they are also checked against the log).
"""
from __future__ import annotations

import argparse
import csv
import json
import os
import platform
import statistics
import subprocess
import sys
import time
from pathlib import Path

import torch

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from socialtrack_plugins.detector.data import DetectionDataset, load_yolo  # noqa: E402
from socialtrack_plugins.detector.flops import count_macs  # noqa: E402
from socialtrack_plugins.detector.infer import load_checkpoint  # noqa: E402
from socialtrack_plugins.detector.model import Backbone, build_model  # noqa: E402
from socialtrack_plugins.detector.train import evaluate  # noqa: E402

H, W = 544, 1024


def machine() -> str:
    from socialtrack_plugins.provenance import cpu_model

    cpu = cpu_model()
    load = os.getloadavg() if hasattr(os, "getloadavg") else (float("nan"),)
    return (f"{platform.system()} {platform.machine()}, {cpu}, {os.cpu_count()} logical CPUs (shared by several "
            f"users), load average {load[0]:.2f} at start; torch {torch.__version__}")


def commit() -> str:
    try:
        head = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True,
                              cwd=ROOT).stdout.strip()
        dirty = subprocess.run(["git", "status", "--porcelain", "--", "socialtrack_plugins/detector",
                                "benchmarks/sofepnet_eval.py"], capture_output=True, text=True, cwd=ROOT).stdout.strip()
        return head + (" (+ uncommitted detector changes)" if dirty else "")
    except Exception:
        return "unknown"


def latency_ms(model, threads: int, reps: int) -> tuple[float, float]:
    torch.set_num_threads(threads)
    x = torch.rand(1, 3, H, W)
    model.eval()
    with torch.no_grad():
        for _ in range(2):
            model.predict(x)
        ts = []
        for _ in range(reps):
            t = time.perf_counter()
            model.predict(x)
            ts.append((time.perf_counter() - t) * 1000)
    return statistics.median(ts), min(ts)


def stage_gflops(depths: tuple) -> list[float]:
    class B(Backbone):
        BASE_DEPTHS = depths

    bb = B(0.33, 0.25, True).eval()
    _, per = count_macs(bb, torch.zeros(1, 3, H, W), by_module=True)
    out = [0.0] * 5
    for name, v in per.items():
        out[0 if name.startswith("stem") else int(name.split(".")[1]) + 1] += 2 * v / 1e9
    return out


def read_log(run: Path) -> list[dict]:
    with open(run / "results.csv") as f:
        return list(csv.DictReader(f))


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--data", required=True, help="synthetic data.yaml")
    ap.add_argument("--ded-run", required=True, nargs="+", help="DED run folder(s), one per seed")
    ap.add_argument("--fpn-run", required=True, nargs="+", help="FPN run folder(s), same seeds in the same order")
    ap.add_argument("--reps", type=int, default=10, help="latency repetitions (median reported)")
    ap.add_argument("--imgsz", type=int, default=256, help="validation image size (as in training)")
    ap.add_argument("--out", default=str(ROOT / "benchmarks" / "results" / "sofepnet.md"))
    args = ap.parse_args()
    stamp_machine, stamp_commit = machine(), commit()
    cmd = "python " + " ".join([Path(sys.argv[0]).as_posix()] + [Path(a).name if os.path.isabs(a) else a
                                                                  for a in sys.argv[1:]])
    torch.manual_seed(0)

    rows = {}
    for neck in ("ded", "fpn"):
        for size in ("n", "s"):
            m = build_model(size, neck).eval()
            m.set_temperature(1.0)
            rows[(neck, size)] = {
                "params_M": sum(p.numel() for p in m.parameters()) / 1e6,
                "gflops": 2 * count_macs(m, torch.zeros(1, 3, H, W)) / 1e9,
                "neck_params_M": sum(p.numel() for p in m.neck.parameters()) / 1e6,
            }
    lat = {}
    for neck in ("ded", "fpn"):
        m = build_model("n", neck).eval()
        m.set_temperature(1.0)
        lat[neck] = {1: latency_ms(m, 1, args.reps)}

    val_items, names = load_yolo(args.data, "val")
    val_ds = DetectionDataset(val_items, args.imgsz)
    torch.set_num_threads(1)
    res = {"ded": [], "fpn": []}
    for neck, runs in (("ded", args.ded_run), ("fpn", args.fpn_run)):
        for run in map(Path, runs):
            model = load_checkpoint(run / "last.pt")
            met = evaluate(model, val_ds)
            log = read_log(run)
            last = log[-1]
            res[neck].append({"run": run.name, "metrics": met, "log": log, "iters": int(last["iters"]),
                              "wall_s": float(last["elapsed_s"]), "cpu_s": float(last.get("cpu_s", "nan")),
                              "log_map50": float(last["map50"])})

    import numpy as np

    from socialtrack_plugins.detector.infer import SOFEPNetDetector

    blank = {}
    for neck, run in (("ded", Path(args.ded_run[0])), ("fpn", Path(args.fpn_run[0]))):
        det = SOFEPNetDetector(run / "last.pt")
        blank[neck] = det.detect(np.full((H, W, 3), 114, np.uint8)).shape
    early = stage_gflops(Backbone.BASE_DEPTHS)
    yolo_order = stage_gflops((3, 6, 9, 3))

    L = []
    L.append("# SOFEPNet: DED neck vs plain FPN (same backbone, head, data and budget)\n")
    L.append(f"- command: `{cmd}`")
    L.append(f"- commit: {stamp_commit}")
    L.append(f"- machine: {stamp_machine}")
    L.append(f"- date: {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}")
    L.append("- data: `socialtrack detector synth --out SYN --train 800 --val 200 --imgsz 256 --seed 0`")
    L.append("- each training run: `nice -n 10 socialtrack detector train --data SYN/data.yaml --neck {ded,fpn} "
             "--size n --epochs 4 --batch 8 --imgsz 256 --warmup-iters 50 --val-every 1 --seed {0,1} --threads 1 "
             "--out RUNS/<run>` (run folders named below; two runs at a time in parallel on the shared CPU)\n")
    L.append("Data: the seeded synthetic small-object set (`socialtrack detector synth --train 800 --val 200 "
             "--imgsz 256 --seed 0`; objects 4-32 px, 3 classes, distractors, occlusion, blur, noise). "
             "It is *not* UAVDT: these figures show that the detector and its training converge, and how DED and "
             "FPN compare on this data; they say nothing about the paper's UAVDT numbers.\n")
    L.append("## Size and cost at 1024x544 (batch 1)\n")
    L.append("GFLOPs = 2 x multiply-accumulates from `socialtrack_plugins/detector/flops.py` (hook-based: Conv2d, "
             "dynamic conv incl. kernel aggregation, DySample grid_sample; BN/activations not counted). Latency: "
             f"`model.predict` (backbone + neck + head + box decoding, no NMS), median of {args.reps} runs after 2 "
             "warm-ups, on a CPU shared with other jobs (so only the ratio between rows is meaningful).\n")
    L.append("| neck | size | params (M) | neck params (M) | GFLOPs | CPU latency, 1 thread (ms, median / min) |")
    L.append("|---|---|---|---|---|---|")
    for (neck, size), r in rows.items():
        lt = f"{lat[neck][1][0]:.0f} / {lat[neck][1][1]:.0f}" if size == "n" else "-"
        L.append(f"| {neck.upper()} | {size} | {r['params_M']:.3f} | {r['neck_params_M']:.3f} | {r['gflops']:.2f} | "
                 f"{lt} |")
    L.append("\nBackbone compute by stage (size n, GFLOPs at 1024x544; stem, stride 4, 8, 16, 32 incl. SPPF): "
             f"ours (C3 depths 9,6,3,3 x 0.33) = {', '.join(f'{v:.2f}' for v in early)}; the YOLOv5 order "
             f"(3,6,9,3 x 0.33) would be {', '.join(f'{v:.2f}' for v in yolo_order)}.\n")
    L.append(f"## Accuracy from equal training budgets (synthetic val split, {len(val_ds)} images at "
             f"{args.imgsz}x{args.imgsz})\n")
    L.append("Both runs: size n, SGD (Nesterov, momentum 0.937, wd 5e-4), cosine LR 0.01 -> 0.0001, 50 warm-up "
             "iterations, batch 8, horizontal/vertical flips, seeds 0 and 1 (init, shuffling, flips), EMA weights; "
             "same iterations. mAP: our COCO-style implementation (checked against pycocotools in tests/detector), conf 0.001, NMS IoU 0.6, 300 dets.\n")
    L.append("| neck | run (seed) | iterations | train wall (s) | train CPU (s) | mAP50 | mAP50-95 | "
             "AP50 car / truck / person |")
    L.append("|---|---|---|---|---|---|---|---|")
    means = {}
    for neck in ("ded", "fpn"):
        for r in res[neck]:
            ap50 = " / ".join(f"{v:.3f}" for v in r["metrics"]["ap50_per_class"])
            L.append(f"| {neck.upper()} | {r['run']} | {r['iters']} | {r['wall_s']:.0f} | {r['cpu_s']:.0f} | "
                     f"{r['metrics']['map50']:.4f} | {r['metrics']['map50_95']:.4f} | {ap50} |")
        m50 = [r["metrics"]["map50"] for r in res[neck]]
        m95 = [r["metrics"]["map50_95"] for r in res[neck]]
        means[neck] = (statistics.mean(m50), statistics.mean(m95))
        L.append(f"| {neck.upper()} | mean of {len(m50)} | | | | {means[neck][0]:.4f} | {means[neck][1]:.4f} | |")
    L.append("\nValidation after each epoch (first run of each neck, from its results.csv):\n")
    L.append("| epoch | DED mAP50 | DED mAP50-95 | FPN mAP50 | FPN mAP50-95 |")
    L.append("|---|---|---|---|---|")
    for a, b in zip(res["ded"][0]["log"], res["fpn"][0]["log"]):
        L.append(f"| {a['epoch']} | {a['map50']} | {a['map50_95']} | {b['map50']} | {b['map50_95']} |")
    d50 = means["ded"][0] - means["fpn"][0]
    d5095 = means["ded"][1] - means["fpn"][1]
    spread = [abs(a["metrics"]["map50"] - b["metrics"]["map50"]) for rs in res.values() for a, b in zip(rs, rs[1:])]
    L.append(f"\nDED - FPN (means): mAP50 {d50:+.4f}, mAP50-95 {d5095:+.4f}. Seed-to-seed mAP50 spread within a neck: "
             + (", ".join(f"{v:.4f}" for v in spread) if spread else "not measured (one seed)") + ".\n")
    rd, rf = rows[("ded", "n")], rows[("fpn", "n")]
    cost = (f"DED costs {100 * (rd['params_M'] / rf['params_M'] - 1):+.1f} % parameters, "
            f"{100 * (rd['gflops'] / rf['gflops'] - 1):+.1f} % GFLOPs and "
            f"{100 * (lat['ded'][1][0] / lat['fpn'][1][0] - 1):+.1f} % median CPU latency against FPN (size n).")
    if spread and abs(d50) <= max(spread):
        verdict = ("Verdict: on this synthetic data DED does **not** improve on the plain FPN — the mAP difference is "
                   "within the seed-to-seed spread. The paper's claim (DED > FPN on UAVDT) is neither confirmed nor "
                   "refuted here.")
    else:
        verdict = (f"Verdict: DED {'beats' if d50 > 0 else 'trails'} FPN by more than the seed-to-seed spread on "
                   "this synthetic data (two seeds only).")
    L.append(cost + " " + verdict + "\n")
    L.append(f"Trained checkpoints on a blank grey 1024x544 image, `SOFEPNetDetector(last.pt).detect` (conf 0.25): "
             f"DED -> shape {blank['ded']}, FPN -> shape {blank['fpn']}.\n")
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text("\n".join(L) + "\n")
    js = {"command": cmd, "commit": stamp_commit, "machine": stamp_machine,
          "cost": {f"{k[0]}_{k[1]}": v for k, v in rows.items()},
          "latency_ms": {n: {str(t): v for t, v in d.items()} for n, d in lat.items()},
          "stage_gflops": {"ours": early, "yolov5_order": yolo_order},
          "accuracy": {n: [{k: v for k, v in r.items() if k != "log"} for r in rs] for n, rs in res.items()}}
    out.with_suffix(".json").write_text(json.dumps(js, indent=2))
    print("\n".join(L))
    for neck, rs in res.items():
        for r in rs:
            if abs(r["metrics"]["map50"] - r["log_map50"]) > 1e-3:
                print(f"WARNING: {neck} {r['run']}: re-evaluated mAP50 differs from the training log", file=sys.stderr)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
