#!/usr/bin/env python3
"""The independent reference for lenssim's structural similarity index:
scikit-image's structural_similarity with the parameters of Wang et al.
2004 (Gaussian window, sigma 1.5, K1 0.01, K2 0.03, population covariance,
data range 1). Usage: ssim_reference.py A.f32 B.f32 WIDTH HEIGHT, each file
WIDTH x HEIGHT little-endian float32 values, row by row. Prints the mean
index and, after it, the index at the centre pixel."""
import sys

import numpy as np
from skimage.metrics import structural_similarity

a_path, b_path, w, h = sys.argv[1], sys.argv[2], int(sys.argv[3]), int(sys.argv[4])
a = np.fromfile(a_path, dtype="<f4").reshape(h, w).astype(np.float64)
b = np.fromfile(b_path, dtype="<f4").reshape(h, w).astype(np.float64)
mean, full = structural_similarity(a, b, gaussian_weights=True, sigma=1.5, use_sample_covariance=False,
                                   data_range=1.0, K1=0.01, K2=0.03, full=True)
print("%.12f %.12f" % (mean, full[h // 2, w // 2]))
