"""The paper's Fig. 3 (eta and eta_r of the sea-bottom manoeuvre) from Python, with matplotlib.

Needs matplotlib beside the package (`pip install matplotlib`; the package itself needs only
NumPy). Writes the figure to the path given, default `out/python/fig3_eta.png`:

    python crates/python/examples/fig3.py [OUT.png]
"""
import pathlib
import sys

try:
    import matplotlib

    matplotlib.use("Agg")  # no display needed
    import matplotlib.pyplot as plt
except ImportError:
    sys.exit("fig3.py needs matplotlib: pip install matplotlib")

import digital_sg_adaptive as dsa

out = pathlib.Path(sys.argv[1] if len(sys.argv) > 1 else "out/python/fig3_eta.png")
out.parent.mkdir(parents=True, exist_ok=True)
r = dsa.run_scenario()  # the embedded paper case: a dict of NumPy arrays
fig, axes = plt.subplots(3, 2, figsize=(11, 8), sharex=True)
units = {"x": "m", "y": "m", "z": "m", "phi": "rad", "theta": "rad", "psi": "rad"}
for ax, name in zip(axes.flat, units):
    ax.plot(r["t"], r["ref_" + name], "k", lw=1, label="reference")
    ax.plot(r["t"], r[name], lw=2, alpha=0.7, label="vehicle")
    ax.set_title(f"{name} ({units[name]})")
axes[0, 0].legend()
fig.supxlabel("t (s)")
fig.savefig(out, dpi=120)
print(f"wrote {out}")
