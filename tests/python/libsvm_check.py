"""Trains libsvm (through scikit-learn's SVC) on the problem in a JSON file and prints its
solution: the dual coefficients y_i*alpha_i by training index, rho, and decision values.

usage: libsvm_check.py problem.json
problem: {"x": [[...], ...], "y": [1 or -1, ...], "kernel": "rbf" | "linear" | "poly",
          "gamma": g, "coef0": c0, "degree": d, "c": C, "test": [[...], ...]}
"""

import json
import sys

from sklearn.svm import SVC

p = json.load(open(sys.argv[1]))
clf = SVC(
    C=p["c"],
    kernel=p["kernel"],
    gamma=p["gamma"],
    coef0=p["coef0"],
    degree=p["degree"],
    tol=1e-3,
    shrinking=False,
)
clf.fit(p["x"], p["y"])
# scikit-learn orders classes ascending (-1 first), so its decision is positive for +1 and its
# dual coefficients are y_i * alpha_i; libsvm's rho is minus the intercept.
coef = [0.0] * len(p["x"])
for k, i in enumerate(clf.support_):
    coef[int(i)] = float(clf.dual_coef_[0][k])
print(
    json.dumps(
        {
            "coef": coef,
            "rho": float(-clf.intercept_[0]),
            "decision": [float(v) for v in clf.decision_function(p["test"])],
        }
    )
)
