"""Sweep throughput: serial against a 2-worker LocalCluster, in the same run.

The study: the lab arm, the paper's plan for N = 10 modes (90 degrees in 2 s), EI +-10 %
uniform, a truth model of 20 modes, peaks on 401 times; 2000 samples by default.

Printed: the serial time and the per-sample cost, the cluster's start-up, the sweep time
on the cluster and the speed-up (serial / cluster, without and with the start-up), the
overhead per batch measured directly (a batch of no samples sent through the cluster, with
the same arguments) and implied (``(workers * cluster time - serial time) / batches``), and a
check that both runs wrote the same ``samples.parquet``, byte for byte.

Then the cost of one sample against the truth model's size ``M`` (best of five).

Usage: ``python benchmarks/bench_sweep.py [--samples 2000] [--workers 2]``
"""

from __future__ import annotations

import argparse
import os
import tempfile
import textwrap
import time
from pathlib import Path

# BLAS on one thread in this process too, as in Dask's workers (and as the sweep sets it with
# threadpoolctl): the serial baseline uses one core, and its rows are the workers' bit for bit
for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

STUDY = """
seed = 2026
samples = {samples}
truth_modes = 20
peak_samples = 401
batch_size = {batch}

[beam]
builtin = "lab-arm"

[plan]
family = "paper"
n_modes = 10
angle_deg = 90
duration = 2.0

[dispersions]
EI = {{ distribution = "uniform", percent = 10 }}
"""


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--samples", type=int, default=2000)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--batch", type=int, default=50, help="samples per batch (50)")
    args = parser.parse_args()

    from distributed import Client

    import hubbeam
    from hubbeam.study import load_study
    from hubbeam.sweep import _local_cluster

    tmp = Path(tempfile.mkdtemp(prefix="bench_sweep-"))
    path = tmp / "study.toml"
    path.write_text(textwrap.dedent(STUDY.format(samples=args.samples, batch=args.batch)))
    study = load_study(path)
    n_batches = -(-args.samples // args.batch)

    t = time.perf_counter()
    serial = hubbeam.sweep(study, tmp / "serial", workers=1, plot=False, progress=False)
    t_serial = time.perf_counter() - t

    t = time.perf_counter()
    cluster = _local_cluster(args.workers)  # the cluster hubbeam.sweep starts itself
    client = Client(cluster)
    client.wait_for_workers(args.workers)
    t_start = time.perf_counter() - t
    try:
        t = time.perf_counter()
        hubbeam.sweep(study, tmp / "cluster", executor=client, plot=False, progress=False)
        t_cluster = time.perf_counter() - t
        # overhead of one batch through the cluster: the same arguments, no samples
        blob = client.scatter(
            (tmp / "cluster" / "plans" / "case-0000.pickle").read_bytes(), broadcast=True
        )
        from hubbeam.sweep import run_batch

        client.gather(client.submit(run_batch, study, blob, 0, [], pure=False))  # warm
        reps = 40
        t = time.perf_counter()
        for _ in range(reps):
            client.gather(client.submit(run_batch, study, blob, 0, [], pure=False))
        t_round = (time.perf_counter() - t) / reps
    finally:
        client.close()
        cluster.close()

    same = (tmp / "serial" / "samples.parquet").read_bytes() == (
        tmp / "cluster" / "samples.parquet"
    ).read_bytes()
    per_sample = t_serial / args.samples
    implied = (args.workers * t_cluster - t_serial) / n_batches
    print(f"study: lab arm, N = 10, truth 20 modes, {args.samples} samples, batch {args.batch}")
    print(f"serial ({serial.batches_run} batches)     {t_serial:8.2f} s")
    print(f"per-sample cost (serial)      {1e3 * per_sample:8.2f} ms")
    print(f"LocalCluster start-up         {t_start:8.2f} s  ({args.workers} workers x 1 thread)")
    print(f"cluster sweep                 {t_cluster:8.2f} s")
    print(f"speed-up                      {t_serial / t_cluster:8.2f} x")
    print(f"speed-up with start-up        {t_serial / (t_cluster + t_start):8.2f} x")
    print(f"overhead per batch, measured  {1e3 * t_round:8.2f} ms (empty batch round trip)")
    print(
        f"overhead per batch, implied   {1e3 * implied:8.2f} ms "
        f"({100 * implied / (args.batch * per_sample):.1f} % of a batch)"
    )
    print(f"identical samples.parquet     {same}")
    print()
    print("cost of one sample against the truth model's size (best of 5, one core):")
    print("   M   per sample")
    for m, seconds in sample_costs(tmp):
        print(f"{m:4d}   {1e3 * seconds:8.1f} ms")


def sample_costs(tmp: Path, sizes=(10, 20, 40, 60), repeats: int = 5):
    """``(M, seconds)``: one sample of the benchmark's plan on truth models of ``M`` modes."""
    from hubbeam.study import load_study
    from hubbeam.sweep import blas_single_thread, evaluate_sample, plan_case

    out = []
    for m in sizes:
        path = tmp / f"cost_{m}.toml"
        text = STUDY.format(samples=1, batch=1).replace("truth_modes = 20", f"truth_modes = {m}")
        path.write_text(textwrap.dedent(text))
        study = load_study(path)
        case = plan_case(study, 0)
        best = float("inf")
        with blas_single_thread():
            for _ in range(repeats):
                t = time.perf_counter()
                evaluate_sample(study, case, 0)
                best = min(best, time.perf_counter() - t)
        out.append((m, best))
    return out


if __name__ == "__main__":
    main()
