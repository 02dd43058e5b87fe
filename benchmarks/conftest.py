"""Record the machine's cores and BLAS threading with every saved benchmark run."""

import os

import numpy as np


def pytest_benchmark_update_machine_info(config, machine_info):
    machine_info["cores"] = os.cpu_count()
    machine_info["threads_env"] = {
        k: os.environ.get(k) for k in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")
    }
    try:
        machine_info["numpy_blas"] = np.show_config(mode="dicts")["Build Dependencies"]["blas"]
    except Exception:  # older numpy without mode="dicts"
        machine_info["numpy_blas"] = "unknown"
