"""The fields of a scene: one row per field, its default (the paper's scene), type, bounds, units and meaning.

``skroll.scene`` validates and writes scenes from this table and ``skroll.model`` builds its records
from it, so a new field is one new row here (the row's keys: docstring of ``skroll.scene``).
"""

import math

SCHEMA = {
    "tire": {
        "outer_radius": {"default": 312.8, "type": "float", "gt": 0, "doc": "R0, outer (tread) radius, mm"},
        "inner_radius": {"default": 272.8, "type": "float", "gt": 0, "doc": "Ri, inner (rim) radius, mm"},
        "tread_width": {"default": 149.0, "type": "float", "gt": 0, "doc": "H0, width at R0, mm"},
        "base_width": {"default": 162.6, "type": "float", "gt": 0, "doc": "Hi, width at Ri, mm"},
        "shoulder_radius": {
            "default": 0.0,
            "type": "float",
            "ge": 0,
            "doc": "rho_s, radius of the rounded tread corners (0 = sharp; < min(H0/2, R0 - Ri)), mm",
        },
        "crown_radius": {
            "default": math.inf,
            "type": "float",
            "gt": 0,
            "allow_inf": True,
            "doc": "R_c, radius of the crowned tread in the section (inf = flat; > H0/2), mm",
        },
    },
    "rubber": {
        "bulk_modulus": {"default": 108.0, "type": "float", "gt": 0, "doc": "K, bulk modulus, MPa"},
        "shear_modulus": {"default": 3.9, "type": "float", "ge": 0, "doc": "G, equilibrium shear modulus, MPa"},
        "viscous_shear_modulus": {
            "default": 3.2,
            "type": "float",
            "ge": 0,
            "doc": "G*, shear modulus of the viscous branch, MPa",
        },
        "flow_exponent_m": {"default": 1.0, "type": "float", "ge": 0, "doc": "m, stress exponent of the flow law, 1"},
        "flow_exponent_n": {"default": 1.0, "type": "float", "ge": 0, "doc": "n, stretch exponent of the flow law, 1"},
        "b_over_omega": {"default": 0.147, "type": "float", "ge": 0, "doc": "B/omega of the flow law, MPa^-(m+1)"},
        "epsilon0": {
            "default": 0.01,
            "type": "float",
            "gt": 0,
            "doc": "eps0 of the flow law (provisional, to be calibrated), 1",
        },
    },
    "drum": {
        "radius": {
            "default": 1000.0,
            "type": "float",
            "gt": 0,
            "allow_inf": True,
            "doc": "Rd, drum radius (inf = flat road), mm",
        },
    },
    "operation": {
        "load": {"default": 11500.0, "type": "float", "gt": 0, "doc": "F1, radial load on the axle, N"},
        "speed_kmh": {"default": 60.0, "type": "float", "gt": 0, "doc": "V, drum surface speed, km/h"},
        "drive": {
            "default": "free",
            "type": ("free", "axle_torque", "slip_ratio"),
            "doc": "longitudinal condition: free rolling (M_t = 0), operation.axle_torque or operation.slip_ratio",
        },
        "axle_torque": {
            "default": 0.0,
            "type": "float",
            "doc": 'M_axle with operation.drive = "axle_torque" (> 0 brakes, < 0 drives), N.mm',
        },
        "slip_ratio": {
            "default": 0.0,
            "type": "float",
            "gt": -1,
            "lt": 1,
            "doc": 'kappa = (omega R_e - V)/V with operation.drive = "slip_ratio" (> 0 drives), 1',
        },
        "slip_angle": {
            "default": 0.0,
            "type": "float",
            "gt": -45,
            "lt": 45,
            "doc": "alpha, angle of the drum surface velocity to the tire plane (needs mesh.half_model = false), deg",
        },
    },
    "contact": {
        "normal_penalty": {"default": 2000.0, "type": "float", "gt": 0, "doc": "kn, normal penalty, MPa/mm"},
        "tangential_penalty": {"default": 2000.0, "type": "float", "gt": 0, "doc": "kt, tangential penalty, MPa/mm"},
        "quadrature": {
            "default": "nodal",
            "type": ("nodal", "gauss"),
            "doc": "contact points: tread nodes (lumped areas) or facet Gauss points",
        },
        "static_tangential": {
            "default": "frictionless",
            "type": ("frictionless", "stick"),
            "doc": "tangential contact law of the immovable tire",
        },
        "friction_coefficient": {
            "default": math.inf,
            "type": "float",
            "gt": 0,
            "allow_inf": True,
            "doc": "mu, Coulomb friction coefficient in rolling (inf = full adhesion), 1",
        },
    },
    "mesh": {
        "phi_minus": {
            "default": -math.pi / 3,
            "type": "float",
            "ge": -math.pi,
            "lt": 0,
            "doc": "phi-, inlet end of the sector, rad",
        },
        "phi_plus": {
            "default": math.pi / 3,
            "type": "float",
            "gt": 0,
            "le": math.pi,
            "doc": "phi+, outlet end of the sector, rad",
        },
        "fine_half_angle": {
            "default": 0.3,
            "type": "float",
            "gt": 0,
            "doc": "a, half-angle of the uniformly fine zone around phi = 0, rad",
        },
        "n_fine": {"default": 48, "type": "int", "ge": 1, "doc": "elements across the fine zone [-a, a]"},
        "growth": {
            "default": 1.15,
            "type": "float",
            "ge": 1,
            "le": 2,
            "doc": "ratio of consecutive element sizes outside the fine zone, 1",
        },
        "n_radial": {"default": 8, "type": "int", "ge": 1, "doc": "elements through the rubber thickness"},
        "radial_ratio": {
            "default": 1.0,
            "type": "float",
            "gt": 0,
            "doc": "innermost over outermost radial element thickness (1 = uniform, > 1 grades toward the tread), 1",
        },
        "n_axial": {"default": 6, "type": "int", "ge": 1, "doc": "elements across HALF the width"},
        "full_revolution": {
            "default": False,
            "type": "bool",
            "doc": "the whole 360 deg ring, viscous strain periodic (mesh.phi_minus/phi_plus unused)",
        },
        "half_model": {"default": True, "type": "bool", "doc": "model x3 >= 0 only, with u3 = 0 on x3 = 0"},
        "plane_strain": {"default": False, "type": "bool", "doc": "one element layer, u3 = 0 everywhere"},
        "quadrature": {"default": 2, "type": "int", "ge": 2, "le": 3, "doc": "Gauss points per direction (2 or 3)"},
        "volumetric": {
            "default": "bbar",
            "type": ("bbar", "full"),
            "doc": "mean-dilatation B-bar (no volumetric locking) or full integration (the paper's)",
        },
    },
    "static": {
        "modulus": {
            "default": "relaxed",
            "type": ("relaxed", "instantaneous"),
            "doc": "shear modulus of the immovable tire: G (relaxed) or G + G* (instantaneous)",
        },
        "load_steps": {"default": 4, "type": "int", "ge": 1, "doc": "load increments for the stick tangential law"},
        "keep_unconverged": {
            "default": False,
            "type": "bool",
            "doc": "write results marked converged = false instead of stopping with an error",
        },
    },
    "solver": {
        "linear": {"default": "auto", "type": ("auto", "pardiso", "cholmod", "amg", "superlu"), "doc": "linear solver"},
        "rtol": {
            "default": 1e-10,
            "type": "float",
            "gt": 0,
            "lt": 1e-3,
            "doc": "relative residual tolerance of a linear solve, 1",
        },
        "max_cg_iterations": {"default": 2000, "type": "int", "ge": 1, "doc": "iteration cap of one CG solve"},
        "max_iterations": {"default": 50, "type": "int", "ge": 1, "doc": "outer (active-set) iterations"},
    },
    "rolling": {
        "integrator": {
            "default": "implicit",
            "type": ("implicit", "rk4"),
            "doc": "row integrator of the viscous strain (rk4 = the paper's scheme)",
        },
        # measured: docs/numerics.md#outer-iteration-rk4-start-and-stop-rule
        "explicit_until": {
            "default": 1e-3,
            "type": "float",
            "ge": 0,
            "lt": 1,
            "doc": "with integrator = implicit, march rk4 (3x cheaper) while the relative "
            "displacement change is above this and rk4 stays stable; 0 = implicit throughout",
        },
        "tolerance": {
            "default": 1e-6,
            "type": "float",
            "gt": 0,
            "lt": 1e-2,
            "doc": "convergence: estimated relative error of u left, change · ρ/(1 − ρ) with ρ the "
            "observed contraction of the change, 1",
        },
        "max_iterations": {"default": 80, "type": "int", "ge": 1, "doc": "outer fixed-point iterations"},
        "anderson_depth": {
            "default": 6,
            "type": "int",
            "ge": 0,
            "doc": "iterates kept by the Anderson acceleration (0 = plain fixed point)",
        },
        "keep_unconverged": {
            "default": False,
            "type": "bool",
            "doc": "write results marked converged = false instead of stopping with an error",
        },
    },
    # self-heating (docs/model.md §10): read only by ``skroll heat`` / skroll.thermal.heating; SI units here
    "thermal": {
        "ambient_temperature": {
            "default": 25.0,
            "type": "float",
            "gt": -273.15,
            "doc": "T_air, ambient air (and drum) temperature, degC",
        },
        "reference_temperature": {
            "default": 25.0,
            "type": "float",
            "gt": -273.15,
            "doc": "T_ref, temperature at which the [rubber] constants hold (a_T = 1), degC",
        },
        "conductivity": {
            "default": 0.25,
            "type": "float",
            "gt": 0,
            "doc": "k, thermal conductivity of the rubber, W/(m K) (filled NR/SBR 0.2-0.3)",
        },
        "heat_capacity": {
            "default": 2.0e6,
            "type": "float",
            "gt": 0,
            "doc": "rho c, volumetric heat capacity of the rubber, J/(m3 K) (1.8-2.2e6)",
        },
        "convection": {
            "default": "mcadams",
            "type": ("mcadams", "given"),
            "doc": "film coefficient of tread and sides: McAdams' forced-convection correlation at the "
            "surface speed, or thermal.h_tread / thermal.h_side as given",
        },
        "h_tread": {"default": 60.0, "type": "float", "ge": 0, "doc": "h on the tread (convection = given), W/(m2 K)"},
        "h_side": {
            "default": 60.0,
            "type": "float",
            "ge": 0,
            "doc": "h on the side walls (convection = given), W/(m2 K)",
        },
        "h_scale": {
            "default": 1.0,
            "type": "float",
            "ge": 0,
            "doc": "factor on the correlation's h (convection = mcadams), 1",
        },
        "tread_conductance": {
            "default": 0.0,
            "type": "float",
            "ge": 0,
            "doc": "revolution-averaged conductance tread -> drum (at ambient), added to h_tread, W/(m2 K)",
        },
        "rim": {
            "default": "convective",
            "type": ("convective", "fixed"),
            "doc": "rim condition: a convective path through rim and hub (h_rim) or a fixed rim_temperature",
        },
        "h_rim": {
            "default": 25.0,
            "type": "float",
            "ge": 0,
            "doc": "conductance rubber/rim -> air through the steel rim and hub (rim = convective), W/(m2 K)",
        },
        "rim_temperature": {
            "default": 25.0,
            "type": "float",
            "gt": -273.15,
            "doc": "rim temperature (rim = fixed), degC",
        },
        "shift_law": {
            "default": "wlf",
            "type": ("wlf", "arrhenius", "none"),
            "doc": "temperature shift a_T of the flow coefficient: B/omega becomes (B/omega)/a_T(T)",
        },
        "wlf_c1": {"default": 6.14, "type": "float", "ge": 0, "doc": "WLF C1 about reference_temperature, 1"},
        "wlf_c2": {"default": 146.6, "type": "float", "gt": 0, "doc": "WLF C2 about reference_temperature, K"},
        "activation_energy": {
            "default": 60.0,
            "type": "float",
            "ge": 0,
            "doc": "E_a of the Arrhenius shift (shift_law = arrhenius), kJ/mol",
        },
        "tolerance": {
            "default": 0.1,
            "type": "float",
            "gt": 0,
            "doc": "coupling: stop when the temperature changes by less than this between iterations, K",
        },
        "max_iterations": {"default": 20, "type": "int", "ge": 1, "doc": "coupling: fixed-point iterations"},
        "relaxation": {
            "default": 1.0,
            "type": "float",
            "gt": 0,
            "le": 1,
            "doc": "coupling: relaxation factor of each model step of T, T + omega (T_model - T), 1",
        },
        "time_step": {"default": 30.0, "type": "float", "gt": 0, "doc": "transient: time step (BDF2), s"},
        "refresh": {
            "default": 2.0,
            "type": "float",
            "gt": 0,
            "doc": "transient: new rolling solve when T moved by more than this since the last, K",
        },
        "refine": {
            "default": 1,
            "type": "int",
            "ge": 1,
            "le": 8,
            "doc": "section mesh: quads per 3D element row cell, per direction",
        },
    },
    "accuracy": {
        "target": {
            "default": 0.0,
            "type": "float",
            "ge": 0,
            "lt": 1,
            "doc": "skroll roll: relative error of F_R wanted, solved on a ladder of meshes with an error "
            "estimate (docs/numerics.md#accuracy-on-request); 0 = one solve on the scene's mesh, 1",
        },
        "refinement": {
            "default": 1.5,
            "type": "float",
            "gt": 1,
            "le": 2,
            "doc": "factor of the element counts from one rung of the ladder to the next, in every direction, 1",
        },
        "max_rungs": {"default": 5, "type": "int", "ge": 3, "le": 8, "doc": "rungs of the ladder at most"},
        "mesh_from_physics": {
            "default": True,
            "type": "bool",
            "doc": "size the coarsest rung from the static footprint (else: the scene's mesh is the coarsest)",
        },
        "elements_per_contact_length": {
            "default": 8.0,
            "type": "float",
            "ge": 2,
            "doc": "coarsest rung: elements along the static contact length, 1",
        },
        "elements_per_thickness": {
            "default": 4,
            "type": "int",
            "ge": 1,
            "doc": "coarsest rung: radial elements at least (more where they would be over 3x the "
            "circumferential spacing)",
        },
        "elements_per_half_width": {
            "default": 3,
            "type": "int",
            "ge": 1,
            "doc": "coarsest rung: axial elements across half the width at least (more where over 4x the spacing)",
        },
        "sector_study": {
            "default": True,
            "type": "bool",
            "doc": "estimate the sector's truncation (E_out/F_R, one enlarged-sector solve) and grow it, "
            "up to the full ring, until below a third of the target",
        },
    },
}
