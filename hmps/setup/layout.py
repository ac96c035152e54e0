"""Builds the step kernel's :class:`~hmps.kernels.layout.Layout` of a particle set (plain NumPy,
once per model): the interior particles that take the table path, their tiles, and the compact
CSR lists of the others (what each part means: :mod:`hmps.kernels.layout`).

Every per-bond array is formed :data:`~.neighbors.CHUNK` particles at a time, so the transient
memory is one chunk's, not the whole model's bonds (the 4.1M-particle cantilever's bonds at
once would need ~14 GB); the result is the same array for any chunk size.
"""
import numpy as np

from ..kernels.layout import TILE, Layout
from .neighbors import CHUNK, _chunks


def tiles(interior, tile=TILE, max_gap=8):
    """Tiles [i0, i0 + len) of the interior particles: runs of consecutive interior indices,
    merged across gaps of <= max_gap non-interior particles while the span stays <= tile.
    A tile starts and ends on an interior particle."""
    ids = np.flatnonzero(interior)
    t0, tl = [], []
    if not len(ids):
        return t0, tl
    brk = np.flatnonzero(np.diff(ids) != 1) + 1
    runs = [(r[0], len(r)) for r in np.split(ids, brk)]
    cur0, curlen = None, 0
    for r0, rl in runs:
        while rl:
            if cur0 is not None and r0 - (cur0 + curlen) <= max_gap and r0 + 1 - cur0 <= tile:
                take = min(rl, tile - (r0 - cur0))
                curlen = r0 + take - cur0
            else:
                if cur0 is not None:
                    t0.append(cur0)
                    tl.append(curlen)
                take = min(rl, tile)
                cur0, curlen = r0, take
            r0 += take
            rl -= take
    t0.append(cur0)
    tl.append(curlen)
    return t0, tl


def build_layout(geo, label, l0, rtol=1e-9, tile=TILE, max_gap=8, chunk=CHUNK) -> Layout:
    """The :class:`Layout` of a particle set: ``geo`` a :class:`~hmps.kernels.types.Geometry`,
    ``label`` (n,) the material label of each particle (the kernels assume that every
    per-particle constant is the same for particles of one label), ``l0`` the lattice spacing.

    The template is the most common index-offset pattern among the particles with the most
    neighbours; it must be centrally symmetric (else every particle takes the CSR path).
    """
    if tile > TILE:
        raise ValueError(f"tile must be <= {TILE}")
    X0, ptr, nbr, w, Ainv = geo
    X0 = np.asarray(X0, dtype=float)
    n = len(X0)
    label = np.ascontiguousarray(label, dtype=np.int64)
    if label.shape != (n,):
        raise ValueError(f"label must have shape ({n},), got {label.shape}")
    ptr = np.asarray(ptr, dtype=np.int64)
    nbr = np.asarray(nbr)
    cnt = np.diff(ptr)
    Ainv9 = np.ascontiguousarray(Ainv, dtype=float).reshape(n, 9)
    interior, half_off, half_c, half_w, ainv_t = _template(X0, ptr, nbr, w, Ainv9, label, l0, rtol, chunk)
    ax_ptr, ax_off, ax_c = _axis_terms(half_off, half_c)
    t0, tl = tiles(interior, tile, max_gap)
    pad = (-len(half_off)) % 4
    run_ptr, run_off, run_len = _interior_runs(interior, t0, tl)
    bidx = np.flatnonzero(~interior)
    cptr, items = _work_items(bidx, t0, tile)
    bcnt = cnt[bidx]
    bptr = np.zeros(len(bidx) + 1, np.int64)
    np.cumsum(bcnt, out=bptr[1:])
    kidx = np.repeat(ptr[bidx] - bptr[:-1], bcnt) + np.arange(bptr[-1])
    brows = np.repeat(np.arange(len(bidx)), bcnt)
    bwr0 = w[kidx, None] * (X0[nbr[kidx]] - X0[bidx[brows]])
    bs = np.stack([np.bincount(brows, bwr0[:, c], len(bidx)) for c in range(3)], axis=1)
    return Layout(
        n=n, tile_i0=np.asarray(t0, np.uint64), tile_len=np.asarray(tl, np.uint64),
        ax_ptr=ax_ptr, ax_off=ax_off, ax_c=ax_c,
        lap_off=half_off.astype(np.uint64), lap_w=half_w.astype(float), ainv_t=ainv_t,
        half_off=np.concatenate([half_off, np.zeros(pad, np.int64)]).astype(np.uint64),
        half_c=np.ascontiguousarray(np.concatenate([half_c, np.zeros((pad, 3))])),
        half_wl=np.concatenate([half_w, np.zeros(pad)]),
        bidx=bidx.astype(np.uint64), bptr=bptr, bnbr=nbr[kidx].astype(np.uint32),
        bw=np.ascontiguousarray(w[kidx], dtype=float), bwr0=np.ascontiguousarray(bwr0),
        bainv=np.ascontiguousarray(Ainv9[bidx]), bs=np.ascontiguousarray(bs),
        run_ptr=run_ptr, run_off=run_off, run_len=run_len, cptr=cptr, items=items,
        interior=interior, label=label)


def _candidate_offsets(ptr, nbr, cand, kmax):
    """``(slots, index offsets)`` (len(cand), kmax) of the CSR rows of the particles ``cand``."""
    slots = ptr[cand][:, None] + np.arange(kmax)
    return slots, nbr[slots].astype(np.int64) - cand[:, None]


def _top_pattern(ptr, nbr, cand, kmax, chunk):
    """``(offsets, first particle)`` of the most common index-offset pattern among ``cand`` (a
    tie goes to the lexicographically smallest pattern), counted ``chunk`` rows at a time."""
    tally = {}  # pattern bytes -> [count, first particle, pattern]
    for a, b in _chunks(len(cand), chunk):
        _, offs = _candidate_offsets(ptr, nbr, cand[a:b], kmax)
        uniq, first, counts = np.unique(offs, axis=0, return_index=True, return_counts=True)
        for row, f, k in zip(uniq, first, counts):
            tally.setdefault(row.tobytes(), [0, int(cand[a + f]), row])[0] += int(k)
    best = min(tally.values(), key=lambda e: (-e[0], tuple(e[2])))
    return best[2], best[1]


def _template(X0, ptr, nbr, w, Ainv9, label, l0, rtol, chunk) -> tuple:
    """``(interior mask, half offsets, half c, half w, template A^-1)``: the most common
    index-offset pattern among the particles with the most neighbours, if centrally symmetric,
    and the particles that match it (bonds, weights, A^-1 and labels); else no interior particle."""
    n = len(Ainv9)
    cnt = np.diff(ptr)
    interior = np.zeros(n, dtype=bool)
    none = (interior, np.zeros(0, np.int64), np.zeros((0, 3)), np.zeros(0), np.eye(3).ravel())
    kmax = int(cnt.max()) if n else 0
    cand = np.flatnonzero(cnt == kmax) if kmax else np.zeros(0, np.int64)
    if not len(cand):
        return none
    t_off, it = _top_pattern(ptr, nbr, cand, kmax, chunk)  # sorted (CSR rows are sorted by neighbour index)
    tk = slice(ptr[it], ptr[it + 1])
    t_r0, t_w = X0[nbr[tk]] - X0[it], w[tk]
    t_wr0 = t_w[:, None] * t_r0
    pos = np.flatnonzero(t_off > 0)
    partner = np.minimum(np.searchsorted(t_off, -t_off[pos]), kmax - 1)
    symmetric = (len(pos) * 2 == kmax and np.all(t_off[partner] == -t_off[pos])
                 and np.all(np.abs(t_r0[partner] + t_r0[pos]) <= 1e-9 * l0)
                 and np.all(np.abs(t_w[partner] - t_w[pos]) <= rtol * np.abs(t_w[pos])))
    if not symmetric:
        return none
    a_tol = rtol * np.abs(Ainv9[it]).max()
    for a, b in _chunks(len(cand), chunk):
        slots, offs = _candidate_offsets(ptr, nbr, cand[a:b], kmax)
        match = np.all(offs == t_off, axis=1)
        members, ms = cand[a:b][match], slots[match]
        ok = np.all(np.abs(X0[nbr[ms]] - X0[members][:, None, :] - t_r0) <= 1e-9 * l0, axis=(1, 2))
        ok &= np.all(np.abs(w[ms] - t_w) <= rtol * np.abs(t_w), axis=1)
        ok &= np.all(np.abs(Ainv9[members] - Ainv9[it]) <= a_tol, axis=1)
        ok &= np.all(label[nbr[ms]] == label[members][:, None], axis=1)
        interior[members[ok]] = True
    half_c = 0.5 * (t_wr0[pos] - t_wr0[partner])  # exact zeros stay zero
    return interior, t_off[pos], half_c, 0.5 * (t_w[pos] + t_w[partner]), Ainv9[it].copy()


def _axis_terms(half_off, half_c) -> tuple:
    """``(ptr (4,), offsets, coefficients)`` of the non-zero template coefficients per axis."""
    ax_ptr = np.zeros(4, np.int64)
    ax_off, ax_c = [], []
    for b in range(3):
        sel = half_c[:, b] != 0.0
        ax_off.append(half_off[sel])
        ax_c.append(half_c[sel, b])
        ax_ptr[b + 1] = ax_ptr[b] + sel.sum()
    return ax_ptr, np.concatenate(ax_off).astype(np.uint64), np.concatenate(ax_c).astype(float)


def _interior_runs(interior, t0, tl) -> tuple:
    """``(run_ptr per tile, run offsets, run lengths)``: the runs of consecutive interior particles of each tile."""
    run_ptr, run_off, run_len = [0], [], []
    for a, ln in zip(t0, tl):
        own = np.flatnonzero(interior[a:a + ln])
        brk = np.flatnonzero(np.diff(own) != 1) + 1
        for r in np.split(own, brk):
            run_off.append(r[0])
            run_len.append(len(r))
        run_ptr.append(len(run_off))
    return np.asarray(run_ptr, np.int64), np.asarray(run_off, np.uint64), np.asarray(run_len, np.uint64)


def _work_items(bidx, t0, tile) -> tuple:
    """``(cptr, items)``: the CSR (boundary) particles in chunks of about the work of one tile (a
    CSR particle costs ~3 interior ones), and the tiles and chunks in particle order (tile k as k,
    chunk c as -1 - c)."""
    csr_chunk = max(1, tile // 3)
    cptr = np.arange(0, len(bidx) + csr_chunk, csr_chunk)
    cptr[-1] = len(bidx)
    cptr = np.unique(cptr).astype(np.int64)
    starts = np.concatenate([np.asarray(t0, np.int64), bidx[cptr[:-1]]])
    kinds = np.concatenate([np.arange(len(t0)), -1 - np.arange(len(cptr) - 1)])
    return cptr, kinds[np.argsort(starts, kind="stable")].astype(np.int64)
