#!/usr/bin/env python3
"""Writes the benchmark volumes of tools/compare_convert.sh and tools/compare_ct.sh into DIR:
stent2x.npy (Debian's imageio stent.npz CT, int16 256x128x128, upsampled 2x with linear
interpolation to 512x256x256) and dense192.npy (192^3 float32 standard normal noise, seed 1).
Exits 3 with a message when python3-imageio's stent.npz is absent. Usage: make_ct_data.py DIR"""
import os
import sys

import numpy as np
import scipy.ndimage as nd

out = sys.argv[1]
os.makedirs(out, exist_ok=True)
dense = os.path.join(out, "dense192.npy")
if not os.path.exists(dense):
    np.save(dense, np.random.default_rng(1).standard_normal((192, 192, 192)).astype(np.float32))
stent = os.path.join(out, "stent2x.npy")
if not os.path.exists(stent):
    src = "/usr/lib/python3/dist-packages/imageio/resources/images/stent.npz"
    if not os.path.exists(src):
        print("make_ct_data: %s is absent (Debian package python3-imageio): no CT volume" % src)
        sys.exit(3)
    v = np.load(src)["arr_0"]
    np.save(stent, nd.zoom(v, 2, order=1))
