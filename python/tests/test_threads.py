"""Two Python threads sampling at once (the GIL is released) give the answers one thread gives."""
import threading

import numpy as np

import splinevdb
from conftest import smooth_volume


def test_two_threads_sampling_at_once():
    g = splinevdb.from_numpy(smooth_volume((40, 40, 40), seed=4), spacing=(0.7, 1.0, 1.3))
    smp = splinevdb.Sampler(g)
    rng = np.random.default_rng(9)
    pts = [rng.uniform(0, 30, (200_000, 3)) for _ in range(2)]
    alone = [smp.sample(p) for p in pts]
    assert not np.array_equal(alone[0][0], alone[1][0])
    results = [None, None]
    start = threading.Barrier(2)

    def work(n):
        start.wait()
        results[n] = [smp.sample(pts[n]) for _ in range(3)]

    threads = [threading.Thread(target=work, args=(n,)) for n in range(2)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    for n in range(2):
        for v, grad in results[n]:
            np.testing.assert_array_equal(v, alone[n][0])
            np.testing.assert_array_equal(grad, alone[n][1])
