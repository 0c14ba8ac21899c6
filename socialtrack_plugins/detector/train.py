"""Training and validation of SOFEPNet.

Schedule (paper §4 "Implementation Details"): SGD (momentum 0.937, Nesterov — :class:`SGD`, the update of ``torch.optim.SGD`` —, weight decay 5e-4 on convolution /
linear weights only), learning rate from ``lr0 = 0.01`` to ``lrf = 0.0001`` by cosine annealing over all
iterations, ``lr(t) = lrf + (lr0 - lrf) (1 + cos(pi t / T)) / 2``, after a linear warm-up over the first
``warmup_iters`` iterations (ours; the paper states none). Dynamic-convolution temperature annealed linearly from
30 to 1 over the first 10 % of iterations (Chen et al. 2020). Weights are evaluated and saved as an exponential
moving average (decay ``0.998 (1 - exp(-t / 200))``; ours, as YOLOv5/8 do). Validation: mAP50 and mAP50-95
(``metrics.evaluate_map``) at ``conf = 0.001``, NMS IoU 0.6, at most 300 detections per image. Progress goes to
stdout and one row per epoch to ``results.csv`` (wall and process-CPU seconds included).
"""
from __future__ import annotations

import copy
import csv
import math
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch

from .data import DetectionDataset, collate
from .infer import postprocess, save_checkpoint
from .loss import DetectionLoss
from .metrics import evaluate_map
from .model import SOFEPNet, build_model


class ModelEMA:
    def __init__(self, model: torch.nn.Module, decay: float = 0.998, tau: float = 200.0):
        self.ema = copy.deepcopy(model).eval()
        for p in self.ema.parameters():
            p.requires_grad_(False)
        self.decay, self.tau, self.updates = decay, tau, 0

    @torch.no_grad()
    def update(self, model: torch.nn.Module) -> None:
        self.updates += 1
        d = self.decay * (1 - math.exp(-self.updates / self.tau))
        msd = model.state_dict()
        for k, v in self.ema.state_dict().items():
            if v.dtype.is_floating_point:
                v.mul_(d).add_(msd[k].detach(), alpha=1 - d)
            else:
                v.copy_(msd[k])


class SGD:
    """SGD with Nesterov momentum and decoupled-from-nothing L2 weight decay, the update of ``torch.optim.SGD``
    (dampening 0): ``g = grad + wd * p``; ``buf = g`` at the first update, else ``buf = momentum * buf + g``;
    ``p -= lr * (g + momentum * buf)``. Written out because constructing any ``torch.optim`` optimizer imports
    ``torch._dynamo`` (about 10 s on this machine), which would dominate short runs and the tests.
    """

    def __init__(self, param_groups: list[dict], lr: float, momentum: float = 0.937, nesterov: bool = True):
        self.param_groups = [{"lr": lr, **g, "params": list(g["params"])} for g in param_groups]
        self.momentum, self.nesterov = momentum, nesterov
        self.state: dict[int, torch.Tensor] = {}

    def zero_grad(self, set_to_none: bool = True) -> None:
        for g in self.param_groups:
            for p in g["params"]:
                p.grad = None

    @torch.no_grad()
    def step(self) -> None:
        for g in self.param_groups:
            wd, lr = g.get("weight_decay", 0.0), g["lr"]
            for p in g["params"]:
                if p.grad is None:
                    continue
                d = p.grad.add(p, alpha=wd) if wd else p.grad.clone()
                buf = self.state.get(id(p))
                if buf is None:
                    buf = self.state[id(p)] = d.clone()
                else:
                    buf.mul_(self.momentum).add_(d)
                d = d.add(buf, alpha=self.momentum) if self.nesterov else buf
                p.add_(d, alpha=-lr)


def cosine_lr(it: int, total: int, lr0: float, lrf: float, warmup: int) -> float:
    lr = lrf + (lr0 - lrf) * 0.5 * (1 + math.cos(math.pi * min(it, total) / max(total, 1)))
    if it < warmup:
        lr *= (it + 1) / warmup
    return lr


@torch.no_grad()
def evaluate(model: SOFEPNet, dataset: DetectionDataset, batch: int = 16, conf: float = 0.001, iou: float = 0.6,
             max_det: int = 300) -> dict:
    model.eval()
    dets, gts = [], []
    for i in range(0, len(dataset), batch):
        items = [dataset[j] for j in range(i, min(i + batch, len(dataset)))]
        x = torch.stack([it[0] for it in items])
        boxes, scores = model.predict(x)
        for k, it in enumerate(items):
            dets.append(postprocess(boxes[k], scores[k], conf, iou, max_det).numpy())
            gts.append(it[1].numpy())
    return evaluate_map(dets, gts, model.num_classes)


@dataclass
class TrainConfig:
    epochs: int = 30
    batch: int = 16
    imgsz: int = 256
    lr0: float = 0.01
    lrf: float = 0.0001
    momentum: float = 0.937
    weight_decay: float = 5e-4
    warmup_iters: int = 100
    temp_start: float = 30.0
    temp_anneal_frac: float = 0.1
    val_every: int = 5
    seed: int = 0
    threads: int = 1


def _param_groups(model: torch.nn.Module, wd: float):
    decay, no_decay = [], []
    for name, p in model.named_parameters():
        (decay if p.ndim > 1 else no_decay).append(p)
    return [{"params": decay, "weight_decay": wd}, {"params": no_decay, "weight_decay": 0.0}]


def train(train_items: list, val_items: list, names: tuple, out_dir: str | Path, size: str = "n", neck: str = "ded",
          cfg: TrainConfig = TrainConfig(), dynamic: bool = True, log=print) -> dict:
    """Train a fresh model; writes ``results.csv``, ``last.pt`` and ``best.pt`` (EMA weights) into ``out_dir``."""
    if cfg.epochs < 1 or cfg.batch < 1:
        raise ValueError(f"epochs and batch must be >= 1, got {cfg.epochs}, {cfg.batch}")
    torch.manual_seed(cfg.seed)
    np.random.seed(cfg.seed)
    if cfg.threads:
        torch.set_num_threads(cfg.threads)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    t0, c0 = time.time(), time.process_time()
    train_ds = DetectionDataset(train_items, cfg.imgsz, augment=True, seed=cfg.seed)
    val_ds = DetectionDataset(val_items, cfg.imgsz, augment=False)
    log(f"data: {len(train_ds)} train / {len(val_ds)} val images at {cfg.imgsz}, classes {names} "
        f"({time.time() - t0:.1f}s to load)")
    model = build_model(size, neck, len(names), dynamic, names)
    crit = DetectionLoss(len(names))
    opt = SGD(_param_groups(model, cfg.weight_decay), lr=cfg.lr0, momentum=cfg.momentum, nesterov=True)
    gen = torch.Generator().manual_seed(cfg.seed)
    loader = torch.utils.data.DataLoader(train_ds, batch_size=cfg.batch, shuffle=True, collate_fn=collate,
                                         drop_last=len(train_ds) >= cfg.batch, generator=gen, num_workers=0)
    total = cfg.epochs * len(loader)
    ema = ModelEMA(model)
    csv_path = out / "results.csv"
    fields = ["epoch", "iters", "lr", "loss", "box", "cls", "num_fg", "map50", "map50_95", "elapsed_s", "cpu_s"]
    with open(csv_path, "w", newline="") as f:
        csv.writer(f).writerow(fields)
    best, it, last_metrics = -1.0, 0, {}
    log(f"model: SOFEPNet-{size} neck={neck} dynamic={dynamic}, {sum(p.numel() for p in model.parameters()):,} "
        f"params; {cfg.epochs} epochs x {len(loader)} iters")
    for epoch in range(1, cfg.epochs + 1):
        model.train()
        sums = {"loss": 0.0, "box": 0.0, "cls": 0.0, "num_fg": 0.0}
        n = 0
        for imgs, boxes, labels, mask in loader:
            lr = cosine_lr(it, total, cfg.lr0, cfg.lrf, cfg.warmup_iters)
            for g in opt.param_groups:
                g["lr"] = lr
            frac = min(1.0, it / max(1.0, cfg.temp_anneal_frac * total))
            model.set_temperature(cfg.temp_start + (1.0 - cfg.temp_start) * frac)
            raw = model(imgs)
            loss, parts = crit(raw, model.feature_shapes(*imgs.shape[-2:]), boxes, labels, mask)
            opt.zero_grad(set_to_none=True)
            loss.backward()
            torch.nn.utils.clip_grad_norm_(model.parameters(), 10.0)
            opt.step()
            ema.update(model)
            it += 1
            n += 1
            sums["loss"] += float(loss.detach())
            for k in ("box", "cls", "num_fg"):
                sums[k] += parts[k]
        row = {k: v / max(n, 1) for k, v in sums.items()}
        metrics = {"map50": float("nan"), "map50_95": float("nan")}
        if epoch % cfg.val_every == 0 or epoch == cfg.epochs:
            ema.ema.set_temperature(1.0)
            metrics = evaluate(ema.ema, val_ds)
            last_metrics = metrics
            save_checkpoint(out / "last.pt", ema.ema, {"epoch": epoch, "metrics": metrics})
            if metrics["map50_95"] > best:
                best = metrics["map50_95"]
                save_checkpoint(out / "best.pt", ema.ema, {"epoch": epoch, "metrics": metrics})
        elapsed = time.time() - t0
        with open(csv_path, "a", newline="") as f:
            csv.writer(f).writerow([epoch, it, f"{lr:.6f}", f"{row['loss']:.4f}", f"{row['box']:.4f}",
                                    f"{row['cls']:.4f}", f"{row['num_fg']:.1f}", f"{metrics['map50']:.4f}",
                                    f"{metrics['map50_95']:.4f}", f"{elapsed:.1f}", f"{time.process_time() - c0:.1f}"])
        log(f"epoch {epoch}/{cfg.epochs} it {it} lr {lr:.5f} loss {row['loss']:.3f} (box {row['box']:.3f} "
            f"cls {row['cls']:.3f} fg {row['num_fg']:.0f}) mAP50 {metrics['map50']:.4f} "
            f"mAP50-95 {metrics['map50_95']:.4f} [{elapsed:.0f}s]")
    return {"final": last_metrics, "best_map50_95": best, "elapsed_s": time.time() - t0,
            "cpu_s": time.process_time() - c0, "iters": it,
            "out_dir": str(out)}
