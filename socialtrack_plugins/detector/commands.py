"""``socialtrack detector {train,export,synth}`` (registered by socialtrack_plugins/cli.py).

* ``train``: ``--format yolo --data data.yaml`` | ``--format mot --data ROOT`` | ``--format uavdt --data IMAGES
  --gt GT``; SGD, cosine LR 0.01 -> 0.0001; writes ``results.csv``, ``last.pt``, ``best.pt`` into ``--out`` (default:
  a fresh ``runs/detector/expN`` under the current directory; an ``--out`` that already holds them needs
  ``--exist-ok``). The output folder and the data are checked before training starts.
* ``export --onnx``: ONNX graph of a checkpoint (or an untrained model) at a fixed input size.
* ``synth``: writes the seeded synthetic small-object dataset (YOLO format) used as evidence.
"""
from __future__ import annotations

import argparse

from socialtrack_plugins.cmdline import (
    check_out_dir,
    non_negative_int,
    out_dir_or_fresh,
    positive_int,
    user_input,
)

TRAIN_OUTPUTS = ("last.pt", "best.pt", "results.csv")


def _parse_classes(text: str | None):
    if not text:
        return None
    out = {}
    for part in text.split(","):
        k, _, v = part.partition(":")
        if not v:
            raise ValueError(f"--mot-classes expects 'motid:cls,...', got {text!r}")
        out[int(k)] = int(v)
    return out


def _train(args) -> int:
    from .data import load_dataset
    from .train import TrainConfig, train

    with user_input():  # output folder, class map and data, before any training
        out_checked = check_out_dir(args.out, TRAIN_OUTPUTS, exist_ok=args.exist_ok, task="detector")
        classes = _parse_classes(args.mot_classes)
        tr, names = load_dataset(args.format, args.data, "train", args.gt, args.frame_step, classes)
        va, _ = load_dataset(args.format, args.data, "val", args.gt, args.frame_step, classes)
    out_dir = out_dir_or_fresh(out_checked, "detector")
    if args.max_val:
        va = va[: args.max_val]
    cfg = TrainConfig(epochs=args.epochs, batch=args.batch, imgsz=args.imgsz, lr0=args.lr0, lrf=args.lrf,
                      warmup_iters=args.warmup_iters, val_every=args.val_every, seed=args.seed, threads=args.threads)
    res = train(tr, va, names, out_dir, args.size, args.neck, cfg, dynamic=not args.no_dynamic,
                log=lambda s: print(s, flush=True))
    fin = res["final"]
    print(f"done: mAP50 {fin.get('map50', float('nan')):.4f} mAP50-95 {fin.get('map50_95', float('nan')):.4f} "
          f"in {res['elapsed_s']:.0f}s; weights and results.csv in {res['out_dir']}")
    return 0


def _export(args) -> int:
    from .export import export_onnx
    from .infer import load_checkpoint
    from .model import build_model

    if not args.onnx:
        raise SystemExit("detector export: choose a format (--onnx)")
    model = load_checkpoint(args.weights) if args.weights else build_model(args.size, args.neck, args.num_classes)
    path = export_onnx(model, args.out, args.height, args.width)
    print(f"wrote {path} (input 1x3x{args.height}x{args.width}, outputs boxes, scores; checked with onnx.checker)")
    return 0


def _synth(args) -> int:
    from .synthetic import write_yolo_dataset

    out = write_yolo_dataset(args.out, args.train, args.val, args.imgsz, args.seed, args.ext)
    print(f"wrote {args.train} train / {args.val} val synthetic images to {out} (data.yaml inside)")
    return 0


def register(subparsers) -> None:
    p = subparsers.add_parser("detector", help="SOFEPNet small-object detector: train / export / synth")
    sub = p.add_subparsers(dest="detector_command", metavar="SUBCOMMAND")
    p.set_defaults(func=lambda a: (p.print_help(), 2)[1])

    t = sub.add_parser("train", help="train SOFEPNet (SGD, cosine LR 0.01 -> 0.0001)")
    t.add_argument("--format", choices=("yolo", "mot", "uavdt"), default="yolo")
    t.add_argument("--data", required=True, help="data.yaml or YOLO root | MOT root | UAVDT image root")
    t.add_argument("--gt", default=None, help="UAVDT GT folder (M*_gt_whole.txt)")
    t.add_argument("--mot-classes", default=None, help="MOT class map 'motid:cls,...' (default 1:0)")
    t.add_argument("--frame-step", type=positive_int, default=1, help="use every k-th frame of MOT/UAVDT sequences")
    t.add_argument("--size", choices=("n", "s"), default="n")
    t.add_argument("--neck", choices=("ded", "fpn"), default="ded")
    t.add_argument("--no-dynamic", action="store_true", help="plain convolutions in the backbone")
    t.add_argument("--epochs", type=positive_int, default=30)
    t.add_argument("--batch", type=positive_int, default=16)
    t.add_argument("--imgsz", type=positive_int, default=256)
    t.add_argument("--lr0", type=float, default=0.01)
    t.add_argument("--lrf", type=float, default=0.0001)
    t.add_argument("--warmup-iters", type=non_negative_int, default=100)
    t.add_argument("--val-every", type=positive_int, default=5)
    t.add_argument("--max-val", type=non_negative_int, default=0, help="validate on the first N val images (0 = all)")
    t.add_argument("--seed", type=int, default=0)
    t.add_argument("--threads", type=positive_int, default=1)
    t.add_argument("--out", default=None, help="output folder (default: a fresh runs/detector/expN)")
    t.add_argument("--exist-ok", action="store_true", help="replace last.pt / best.pt / results.csv already in --out")
    t.set_defaults(func=_train)

    e = sub.add_parser("export", help="export to ONNX")
    e.add_argument("--onnx", action="store_true", help="ONNX (opset 17)")
    e.add_argument("--weights", default=None, help="checkpoint (.pt); omitted: an untrained model")
    e.add_argument("--size", choices=("n", "s"), default="n")
    e.add_argument("--neck", choices=("ded", "fpn"), default="ded")
    e.add_argument("--num-classes", type=int, default=3)
    e.add_argument("--height", type=int, default=544)
    e.add_argument("--width", type=int, default=1024)
    e.add_argument("--out", required=True, help="output .onnx path")
    e.set_defaults(func=_export)

    s = sub.add_parser("synth", help="write the seeded synthetic small-object dataset (YOLO format)")
    s.add_argument("--out", required=True)
    s.add_argument("--train", type=int, default=800)
    s.add_argument("--val", type=int, default=200)
    s.add_argument("--imgsz", type=int, default=256)
    s.add_argument("--seed", type=int, default=0)
    s.add_argument("--ext", choices=(".png", ".jpg"), default=".png")
    s.set_defaults(func=_synth)


__all__ = ["register", "argparse"]
