"""The files of a self-heating run: the hot rolling result with its ``thermal`` object, the section's
temperature and source, and the warm-up curve."""

import numpy as np


def write_heating(heating, out_dir):
    """results.json (the hot rolling summary with a ``thermal`` object), fields.vtu (the hot rolling
    fields), thermal.vtu (section: T °C at the nodes, q̄ W/m³ per cell; coordinates mm) and, for a
    warm-up, warmup.csv; each atomically.  Returns the directory."""
    from pathlib import Path

    import meshio

    from ..output import atomic_write, open_atomic, write_results

    out = Path(out_dir)
    (out / "thermal.vtu").unlink(missing_ok=True)
    (out / "warmup.csv").unlink(missing_ok=True)
    mesh = heating.coupling.section.mesh
    points = np.vstack([mesh.p * 1e3, np.zeros(mesh.p.shape[1])]).T  # (r, x3, 0) in mm
    section = meshio.Mesh(
        points,
        [("quad", mesh.t.T)],
        point_data={"temperature_C": heating.T},
        cell_data={"heat_source_W_m3": [heating.q]},
    )
    atomic_write(out / "thermal.vtu", lambda tmp: section.write(str(tmp)))
    if heating.curve is not None:
        with open_atomic(out / "warmup.csv", newline="") as f:
            f.write("time_s,peak_temperature_C,mean_temperature_C,rolling_resistance_N,power_W,rolling_solves\n")
            for row in heating.curve:
                f.write(",".join(f"{v:.10g}" for v in row) + "\n")
    write_results(heating.result.but(thermal=heating.thermal), out)
    return out
