"""The MOT17 val-half ablation with the compiled kernels on and off: are the figures the same to the digit?

Most kernels in ``socialtrack_plugins/kernels.py`` compute their NumPy reference's values to the bit (the unit
tests check that). A few are close but not equal to the bit (their module docstring lists them: STMP's network,
the 9-state camera motion, the one-track Kalman update), because their references' order of summation is the
BLAS / LAPACK library's. This benchmark checks what a user sees: it runs ``socialtrack ablation`` twice per host,
once as installed (kernels on) and once with ``SOCIALTRACK_KERNELS=0`` (every kernel off, the NumPy code), in
fresh processes, and compares every metric TrackEval reports (HOTA, DetA, AssA, MOTA, MOTP, IDF1, IDR, IDP, IDSW,
MT, ML, FP, FN, Frag), over the whole val half and per sequence, and the GMCS / STMP counts. Timings are not
compared.

Usage::

    python benchmarks/kernels_same_metrics.py [--hosts boxmot,ultralytics,trackers]
        [--rows baseline,vackf,full,plus,plus_cmc] [--out benchmarks/results/kernels_same_metrics.md [--exist-ok]]

Nothing is written without ``--out`` (the table is printed); an existing ``--out`` is replaced only with
``--exist-ok``. The ablation runs go to a temporary folder.
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

from _report import add_out_options, check_out, emit, stamp_lines


def _metrics(row: dict) -> dict:
    """The compared values of one ablation row: the summary, the per-sequence metrics and the module counts."""
    out = {f"all/{k}": v for k, v in row["summary"].items()}
    for seq, vals in row["per_sequence"].items():
        out.update({f"{seq}/{k}": v for k, v in vals.items()})
    for k, v in (row.get("socialtrack_stats") or {}).items():
        out[f"stats/{k}"] = v
    return out


def _run(host: str, rows: str, out: Path, kernels_on: bool) -> dict:
    env = dict(os.environ, SOCIALTRACK_KERNELS="1" if kernels_on else "0")
    cmd = [sys.executable, "-m", "socialtrack_plugins.cli", "ablation", "--host", host, "--rows", rows,
           "--no-idsw-analysis", "--no-progress", "--out", str(out), "--name", "k"]
    subprocess.run(cmd, env=env, check=True, capture_output=True, text=True)
    return json.loads((out / "k.json").read_text())


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--hosts", default="boxmot,ultralytics,trackers")
    p.add_argument("--rows", default="baseline,vackf,full,plus,plus_cmc")
    add_out_options(p)
    args = p.parse_args(argv)
    check_out(p, args)

    import socialtrack_plugins.kernels as kernels
    from socialtrack_plugins.evaluation.ablation import provenance

    if not kernels.ENABLED:
        p.error("the compiled kernels are off here (numba missing or SOCIALTRACK_KERNELS=0): nothing to compare")
    table, all_same = [], True
    with tempfile.TemporaryDirectory() as tmp:
        for host in args.hosts.split(","):
            on = _run(host, args.rows, Path(tmp) / f"{host}_on", True)
            off = _run(host, args.rows, Path(tmp) / f"{host}_off", False)
            for tracker, rows_on in on["trackers"].items():
                for r_on, r_off in zip(rows_on, off["trackers"][tracker]):
                    a, b = _metrics(r_on), _metrics(r_off)
                    differ = sorted(k for k in set(a) | set(b) if a.get(k) != b.get(k))
                    all_same &= not differ
                    s = r_on["summary"]
                    table.append((host, r_on["label"], f"{s['HOTA']:.2f} / {s['IDF1']:.2f} / {s['IDSW']}", len(a),
                                  len(differ), ", ".join(differ[:4])))
                    print(host, r_on["label"], len(a), "values,", len(differ), "differ", flush=True)

    prov = provenance()
    command, commit = stamp_lines("kernels_same_metrics.py", argv, prov)
    lines = [
        "# MOT17 val-half ablation with the compiled kernels on and off",
        "",
        command,
        f"{commit}, numpy {prov['versions']['numpy']}, {prov['kernels']}",
        f"- each host's `socialtrack ablation --rows {args.rows}` (bundled detections, TrackEval) run in a fresh "
        "process as installed and with `SOCIALTRACK_KERNELS=0`; compared: every metric over the val half and per "
        "sequence, and the GMCS / STMP counts (timings not compared)",
        "",
        f"**{'Every value is the same with the kernels on and off.' if all_same else 'Some values differ: see the last column.'}**",
        "",
        "| host | row | HOTA / IDF1 / IDSW (kernels on) | values compared | values that differ | which |",
        "|---|---|---|---:|---:|---|",
    ]
    lines += [f"| {h} | {lab} | {hi} | {n} | {d} | {w or '–'} |" for h, lab, hi, n, d, w in table]
    lines.append("")
    text = "\n".join(lines)
    emit(text, args.out)
    return 0 if all_same else 1


if __name__ == "__main__":
    raise SystemExit(main())
