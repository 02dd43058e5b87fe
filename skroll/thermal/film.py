"""The film coefficients of the tire's section to the ambient air (tread, sides, rim) and the
conduction problem's boundary from a model's thermal data (docs/model.md §10)."""

from .conduction import Boundary


def mcadams_h(speed_m_s):
    """Forced-convection film coefficient of a surface in air at speed V (W/(m² K); V in m/s):
    McAdams (Heat Transmission, 1954), h = 5.7 + 3.8 V for V < 4.88 m/s, h = 7.2 V^0.78 above."""
    V = float(speed_m_s)
    return 5.7 + 3.8 * V if V < 4.88 else 7.2 * V**0.78


def film_coefficients(model):
    """{"tread": h, "side": h, "rim": h or None} (W/(m² K)) of a model's thermal data at its speed."""
    th = model.thermal
    if th.convection == "mcadams":
        h = th.h_scale * mcadams_h(model.operation.speed_kmh / 3.6)
        h_tread, h_side = h, h
    else:
        h_tread, h_side = th.h_tread, th.h_side
    return {
        "tread": h_tread + th.tread_conductance,
        "side": h_side,
        "rim": th.h_rim if th.rim == "convective" else None,
    }


def boundary_of(model):
    """The conduction problem's ``Boundary`` for a ``skroll.model.Model`` (all films to the ambient)."""
    th, h = model.thermal, film_coefficients(model)
    Ta = th.ambient_temperature
    films = {"tread": (h["tread"], Ta), "side": (h["side"], Ta)}
    fixed = {}
    if h["rim"] is None:
        fixed["rim"] = th.rim_temperature
    else:
        films["rim"] = (h["rim"], Ta)
    return Boundary(films, fixed)
