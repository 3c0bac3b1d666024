"""How a rollout picks its next node from the decoder's log-probabilities.

`greedy_choice` takes each row's most likely node; `sampling_choice` samples by inverse CDF
(`column_cdf`: the wide case's running sums down the columns, the same sums as a cumsum).
Used by the rollout engine of `service.inference.rollouts`.
"""

from __future__ import annotations

import numpy as np

__all__ = ["column_cdf", "greedy_choice", "sampling_choice"]


def greedy_choice(log_probs: np.ndarray, mask: np.ndarray) -> np.ndarray:
    return log_probs.argmax(axis=1)


def sampling_choice(rng: np.random.Generator):
    """Inverse-CDF sampling from each row's distribution; never picks a masked node.

    Row r takes the number of its cdf entries <= u_r, at most N (cdf: the float64 running sums
    of the float32 probabilities, left to right; u_r uniform below the row's total). With more
    rows than nodes the sums run down the columns of the transposed probabilities instead, one
    vectorised add per node (`column_cdf`; numpy's cumsum costs about 1 us per row): the same
    additions in the same order, so the same picks.
    """

    buffers: dict = {}  # per shape: the column sums and comparisons of the wide case, reused

    def choose(log_probs: np.ndarray, mask: np.ndarray) -> np.ndarray:
        rows, nodes = log_probs.shape
        if rows > nodes:
            if buffers.get("shape") != (rows, nodes):
                buffers.update(
                    shape=(rows, nodes), cdf=np.empty((nodes, rows)), below=np.empty((nodes, rows), bool)
                )
            cdf_t = column_cdf(np.exp(log_probs), out=buffers["cdf"])  # cdf_t[k, r] = cdf[r, k]
            u = rng.random(rows) * cdf_t[-1]
            below = np.less_equal(cdf_t, u, out=buffers["below"])
            # the count of entries <= u per row: bytes summed down the columns
            wide = np.uint16 if nodes < 2**16 else np.int64
            count = np.add.reduce(below.view(np.uint8), axis=0, dtype=wide).astype(np.int64)
            selected = np.minimum(count, nodes - 1)
        else:
            cdf = np.cumsum(np.exp(log_probs), axis=1, dtype=np.float64)
            u = rng.random(rows) * cdf[:, -1]
            selected = np.minimum((cdf <= u[:, None]).sum(axis=1), nodes - 1)
        bad = ~mask[np.arange(rows), selected]
        if bad.any():
            selected[bad] = log_probs[bad].argmax(axis=1)
        return selected

    return choose


def column_cdf(values: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
    """`np.cumsum(values, axis=1, dtype=np.float64).T` (C-contiguous; into `out` if given): the
    same sums, in the same order, one vectorised add per column over every row at once."""
    out = np.empty(values.shape[::-1]) if out is None else out
    np.copyto(out, values.T)  # float32 -> float64 is exact
    add, previous = np.add, out[0]
    for column in out[1:]:
        add(previous, column, out=column)
        previous = column
    return out
