"""Evaluation: the official MOT17 half-val protocols, a TrackEval wrapper, the ablation runner and its reports.

Public pieces (imported lazily by the CLI; importing this package pulls in no host and no TrackEval):

* :mod:`.protocols` — ``BYTETRACK_MOT17``, ``BOTSORT_MOT17`` (official settings as data), ``Protocol``.
* :mod:`.datasets` — ``load_mot17(data=None)`` (bundled ``benchmarks/data/MOT17`` by default), ``slice_sequence``.
* :mod:`.hosts` — ``TrackerRunner`` (boxmot / ultralytics, patched or not), ``FileCMC``, ``Emulation``.
* :mod:`.runner` — ``make_jobs``, ``run_jobs`` (process pool over (row, sequence) jobs), ``aggregate``.
* :mod:`.trackeval_wrapper` — ``evaluate_sequence``, ``combine_sequences``, ``summarize``, ``evaluate_folder``.
* :mod:`.ablation`, :mod:`.report`, :mod:`.idsw`, :mod:`.speed`, :mod:`.uavdt` — rows and tables, the written
  report, identity-switch events, the speed benchmark, the UAVDT detection simulator.
* :mod:`.commands` — ``register(subparsers)``: ``socialtrack ablation`` and ``socialtrack speed``.
"""
