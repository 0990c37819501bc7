"""PNG plots with matplotlib (Agg: no screen needed)."""
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402


def plot_modes(path, rows):
    """Angular frequency and growth rate of each mode against the transport speed."""
    v0, mode = np.asarray(rows["v0"]), np.asarray(rows["mode"])
    omega, growth = np.asarray(rows["omega"]), np.asarray(rows["growth"])
    fig, (ax1, ax2) = plt.subplots(2, 1, sharex=True, figsize=(6, 6))
    for k in np.unique(mode):
        sel = mode == k
        ax1.plot(v0[sel], omega[sel], "o-", ms=3, label=f"mode {k}")
        ax2.plot(v0[sel], growth[sel], "o-", ms=3)
    ax1.set_ylabel("omega [rad/s]")
    ax2.set_ylabel("growth [1/s]")
    ax2.set_xlabel("v0 [m/s]")
    ax1.legend(fontsize="small", ncol=2)
    ax1.grid(True, alpha=0.3)
    ax2.grid(True, alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
