"""Map cases over an executor: in-process, local processes, or a Dask cluster.

* ``workers=1`` (default): one after the other in this process (the Numba kernels
  already use both cores, and the compiled kernels stay warm);
* ``workers=N``: a local process pool;
* ``scheduler="tcp://host:8786"``: a running ``dask.distributed`` scheduler;
  ``scheduler="local"`` starts a local Dask cluster for the run.
Progress is shown as cases finish.
"""
from concurrent.futures import ProcessPoolExecutor, as_completed

from tqdm.auto import tqdm

from . import paths
from .cases import code_version, execute


def run_cases(cases, workers: int = 1, scheduler: str | None = None, progress: bool = True,
              desc: str = "cases") -> list:
    """Records of all ``cases``, in order."""
    cases = list(cases)
    version = code_version()
    cache = paths.cache()  # passed to workers: remote Dask workers need it on a shared file system
    bar = tqdm(total=len(cases), desc=desc, disable=not progress, unit="case")
    records = [None] * len(cases)
    if scheduler is not None:
        from dask.distributed import Client, LocalCluster, as_completed as dask_completed
        cluster = LocalCluster(n_workers=2, threads_per_worker=1, processes=True) if scheduler == "local" else None
        with Client(cluster if cluster is not None else scheduler) as client:
            futures = {client.submit(execute, c, version, cache, pure=False): k for k, c in enumerate(cases)}
            for fut in dask_completed(futures):
                records[futures[fut]] = fut.result()
                bar.update()
        if cluster is not None:
            cluster.close()
    elif workers > 1:
        with ProcessPoolExecutor(max_workers=workers) as pool:
            futures = {pool.submit(execute, c, version, cache): k for k, c in enumerate(cases)}
            for fut in as_completed(futures):
                records[futures[fut]] = fut.result()
                bar.update()
    else:
        for k, c in enumerate(cases):
            bar.set_postfix_str(c.name[:60])
            records[k] = execute(c, version, cache)
            bar.update()
    bar.close()
    return records
