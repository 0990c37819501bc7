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


def _read_csv(path):
    return np.genfromtxt(path, delimiter=",", names=True)


def plot_pulleys(path, history_csv, names):
    """Angular velocity of every pulley against time (the paper's fig. 7)."""
    h = _read_csv(history_csv)
    fig, ax = plt.subplots(figsize=(7, 4))
    for name in names:
        column = f"{name}.omega".replace(".", "")          # genfromtxt drops the dot
        if column in h.dtype.names:
            ax.plot(h["t"], h[column], label=name)
    ax.set_xlabel("t [s]")
    ax.set_ylabel("omega [rad/s]")
    ax.grid(True, alpha=0.3)
    ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def plot_profile(path, profile):
    """Axial force, material speed and contact pressure along the belt (figs. 6 and 8)."""
    rows = [("axial_force", "axial force [N]"), ("speed", "speed [m/s]"),
            ("contact_pressure", "contact pressure [Pa]")]
    rows = [r for r in rows if r[0] in profile]
    fig, axes = plt.subplots(len(rows), 1, sharex=True, figsize=(7, 2.2 * len(rows) + 0.6))
    for ax, (key, label) in zip(np.atleast_1d(axes), rows):
        ax.plot(profile["x"], profile[key])
        ax.set_ylabel(label)
        ax.grid(True, alpha=0.3)
    np.atleast_1d(axes)[-1].set_xlabel("reference arc length x [m]")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def render(path, mesh, scalars="axial_force"):
    """A picture of the belt (and pulleys) with pyvista, off screen; False if no OpenGL."""
    import os
    os.environ.setdefault("VTK_DEFAULT_OPENGL_WINDOW", "vtkEGLRenderWindow")
    try:
        import pyvista as pv
        grid = pv.from_meshio(mesh)
        plotter = pv.Plotter(off_screen=True, window_size=(900, 600))
        belt = grid.threshold((-0.5, 0.5), scalars="part") if "part" in grid.point_data else grid
        plotter.add_mesh(belt, scalars=scalars, line_width=6, cmap="viridis",
                         scalar_bar_args={"title": scalars})
        if "part" in grid.point_data:
            plotter.add_mesh(grid.threshold((0.5, 1e9), scalars="part"), color="gray",
                             line_width=2)
        plotter.view_xy()
        plotter.screenshot(path)
        plotter.close()
        return True
    except Exception:                          # no OpenGL on this machine: skip the picture
        return False
