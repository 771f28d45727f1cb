#!/usr/bin/env python3
"""Manual cross-check of `clutter split` against scikit-multilearn (not run by CI).

    pip install scikit-multilearn scikit-learn
    cargo run --release -p clutter-pipeline -- split --data /tmp/shelf --folds 5 --json > split.json
    python3 clutter-pipeline/tests/skml_compare.py split.json

Prints, for our folds and for IterativeStratification (orders 1 and 2, seeds 0-4), the
worst per-fold deviation of a class count from ideal, the (class, fold) cells beyond 1,
the summed squared deviation and the fold sizes.
"""
import json, sys, numpy as np
from skmultilearn.model_selection import IterativeStratification
d = json.load(open(sys.argv[1]))
Y = np.array(d['frame_labels'])
k = len(d['folds'])
def stats(folds):
    lc = np.array([Y[f].sum(0) for f in folds])
    ideal = Y.sum(0) / k
    dev = np.abs(lc - ideal)
    return dev.max(), (dev > 1 + 1e-9).sum(), (dev ** 2).sum(), [len(f) for f in folds]
print("ours      max dev %.2f, (label,fold) cells over 1: %d, squared dev %.1f, sizes %s" % stats(d['folds']))
for order in (1, 2):
    res = []
    for seed in range(5):
        np.random.seed(seed)
        s = IterativeStratification(n_splits=k, order=order)
        folds = [test for _, test in s.split(np.zeros((len(Y), 1)), Y)]
        res.append(stats(folds))
    print("skml order %d: max dev %s, cells over 1 %s, squared dev %s" % (order, [round(r[0],2) for r in res], [int(r[1]) for r in res], [round(r[2],1) for r in res]))
