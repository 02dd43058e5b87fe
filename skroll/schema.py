"""The fields of a scene: one row per field, its default (the paper's scene), type, bounds, units and meaning.

``skroll.scene`` validates and writes scenes from this table and ``skroll.model`` builds its records
from it, so a new field is one new row here (the row's keys: docstring of ``skroll.scene``).
"""

import math

SCHEMA = {
    "tire": {
        "outer_radius": {
            "default": 312.8,
            "type": "float",
            "gt": 0,
            "range": (1, 1e4),
            "why": "a roller of 1 mm to a wheel of 10 m: the mesh's and the contact's tolerances are absolute, in mm",
            "doc": "R0, outer (tread) radius, mm",
        },
        "inner_radius": {
            "default": 272.8,
            "type": "float",
            "gt": 0,
            "range": (1, 1e4),
            "why": "the rim's radius, 1 mm to 10 m: a radius near 0 puts the axis, where the ring's elements "
            "degenerate, in the mesh",
            "doc": "Ri, inner (rim) radius, mm",
        },
        "tread_width": {
            "default": 149.0,
            "type": "float",
            "gt": 0,
            "range": (1, 1e4),
            "why": "1 mm to 10 m: the mesh's tolerances are absolute, in mm",
            "doc": "H0, width at R0, mm",
        },
        "base_width": {
            "default": 162.6,
            "type": "float",
            "gt": 0,
            "range": (1, 1e4),
            "why": "1 mm to 10 m: the mesh's tolerances are absolute, in mm",
            "doc": "Hi, width at Ri, mm",
        },
        "shoulder_radius": {
            "default": 0.0,
            "type": "float",
            "ge": 0,
            "range": (0, 1e4),
            "why": "a fillet of at most 10 m: the mesh's tolerances are absolute, in mm",
            "doc": "rho_s, radius of the rounded tread corners (0 = sharp; < min(H0/2, R0 - Ri)), mm",
        },
        "crown_radius": {
            "default": math.inf,
            "type": "float",
            "gt": 0,
            "allow_inf": True,
            "range": (1, math.inf),
            "why": "a crown of at least 1 mm (inf: flat); it must also span the tread, R_c > H0/2",
            "doc": "R_c, radius of the crowned tread in the section (inf = flat; > H0/2), mm",
        },
    },
    "rubber": {
        "bulk_modulus": {
            "default": 108.0,
            "type": "float",
            "gt": 0,
            "range": (1e-3, 1e5),
            "why": "K of rubber is about 2e3 MPa, of steel 1.6e5 MPa; the ratio to G + G* is checked too",
            "doc": "K, bulk modulus, MPa",
        },
        "shear_modulus": {
            "default": 3.9,
            "type": "float",
            "ge": 0,
            "range": (0, 3e3),
            "why": "G of a rubber is 0.1-10 MPa, of a glassy polymer about 1e3 MPa: above 3e3 MPa it is no rubber",
            "doc": "G, equilibrium shear modulus, MPa",
        },
        "viscous_shear_modulus": {
            "default": 3.2,
            "type": "float",
            "ge": 0,
            "range": (0, 3e3),
            "why": "G* of a rubber is 0.1-10 MPa, of a glassy polymer about 1e3 MPa: above 3e3 MPa it is no rubber",
            "doc": "G*, shear modulus of the viscous branch, MPa",
        },
        "flow_exponent_m": {
            "default": 1.0,
            "type": "float",
            "ge": 0,
            "range": (0, 10),
            "why": "Bergstrom-Boyce exponents of rubbers are 1-5; past 10 the flow law's power of the stress overflows "
            "the march",
            "doc": "m, stress exponent of the flow law, 1",
        },
        "flow_exponent_n": {
            "default": 1.0,
            "type": "float",
            "ge": 0,
            "range": (0, 10),
            "why": "Bergstrom-Boyce exponents of rubbers are 0-2; past 10 the flow law's power of the chain stretch "
            "overflows the march",
            "doc": "n, stretch exponent of the flow law, 1",
        },
        "b_over_omega": {
            "default": 0.147,
            "type": "float",
            "ge": 0,
            "range": (0, 1e6),
            "why": "past 1e6 the viscous branch relaxes within a millionth of a radian (it is relaxed everywhere) and "
            "the flow stiffness overflows the march",
            "doc": "B/omega of the flow law, MPa^-(m+1)",
        },
        "epsilon0": {
            "default": 0.01,
            "type": "float",
            "gt": 0,
            "range": (1e-6, 10),
            "why": "calibrated values are 1e-3-0.1; below 1e-6 the flow stiffness, as 1/eps0^n, overflows the march; "
            "above 10 it outweighs any chain stretch",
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
        "load": {
            "default": 11500.0,
            "type": "float",
            "gt": 0,
            "range": (1e-9, 1e7),
            "why": "1 nN (F_R, as F1^2, is then rounding noise already) to 1e7 N (1000 t, ten times a mining tire's "
            "load)",
            "doc": "F1, radial load on the axle, N",
        },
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
        "normal_penalty": {
            "default": 2000.0,
            "type": "float",
            "gt": 0,
            "range": (0, 1e7),
            "why": "the penalty rows then outweigh the rubber layer's stiffness 3 (G + G*)/(R0 - Ri) (0.53 MPa/mm "
            "for the paper's tire) by 1e7 and more: the linear solve loses 7 and more of its 16 digits",
            "doc": "kn, normal penalty, MPa/mm",
        },
        "tangential_penalty": {
            "default": 2000.0,
            "type": "float",
            "gt": 0,
            "range": (0, 1e7),
            "why": "the penalty rows then outweigh the rubber layer's stiffness 3 (G + G*)/(R0 - Ri) (0.53 MPa/mm "
            "for the paper's tire) by 1e7 and more: the linear solve loses 7 and more of its 16 digits",
            "doc": "kt, tangential penalty, MPa/mm",
        },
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
            "range": (0, 1e6),
            "why": "mu >= 10 already holds every point of a rubber patch (no rubber reaches it): inf is full adhesion",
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
            "range": (1e-3, 3.141592653589793),
            "why": "1e-3 rad is 0.3 mm of a 313 mm tread, shorter than any contact patch's element",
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
            "range": (0.01, 100),
            "why": "the thinnest radial element at least 1 % of the thickest: beyond, the graded elements' stiffnesses "
            "differ by 1e4 and more",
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
            "range": (1e-15, 1e-3),
            "why": "below 1e-15 a relative residual is below the rounding of the matrix-vector product in double "
            "precision",
            "doc": "relative residual tolerance of a linear solve, 1",
        },
        "max_cg_iterations": {
            "default": 2000,
            "type": "int",
            "ge": 1,
            "range": (1, 1000000),
            "why": "a CG solve past 1e6 iterations has stagnated: bounds the work",
            "doc": "iteration cap of one CG solve",
        },
        "max_iterations": {
            "default": 50,
            "type": "int",
            "ge": 1,
            "range": (1, 10000),
            "why": "an active set settles in fewer than 20 iterations: bounds the work",
            "doc": "outer (active-set) iterations",
        },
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
            "range": (1e-14, 1e-2),
            "why": "below 1e-14 the change of u is below its rounding in double precision",
            "doc": "convergence: estimated relative error of u left, change · ρ/(1 − ρ) with ρ the "
            "observed contraction of the change, 1",
        },
        "max_iterations": {
            "default": 80,
            "type": "int",
            "ge": 1,
            "range": (1, 10000),
            "why": "the fixed point converges in fewer than 100 iterations: bounds the work",
            "doc": "outer fixed-point iterations",
        },
        "anderson_depth": {
            "default": 6,
            "type": "int",
            "ge": 0,
            "range": (0, 100),
            "why": "each kept iterate is a vector of all dofs; past 100 the least-squares fit is ill-conditioned",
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
            "range": (-60, 200),
            "why": "the rubbery range: above the glass transition (-70 degC for NR) and below reversion and "
            "decomposition (about 200 degC), where the shift law holds",
            "doc": "T_air, ambient air (and drum) temperature, degC",
        },
        "reference_temperature": {
            "default": 25.0,
            "type": "float",
            "gt": -273.15,
            "range": (-60, 200),
            "why": "the rubbery range: above the glass transition (-70 degC for NR) and below reversion and "
            "decomposition (about 200 degC), where the shift law holds",
            "doc": "T_ref, temperature at which the [rubber] constants hold (a_T = 1), degC",
        },
        "conductivity": {
            "default": 0.25,
            "type": "float",
            "gt": 0,
            "range": (1e-3, 1e9),
            "why": "rubber 0.2-0.3, copper 400 W/(m K); 1e9 is already the isothermal limit, and beyond it the "
            "conduction solve loses its digits",
            "doc": "k, thermal conductivity of the rubber, W/(m K) (filled NR/SBR 0.2-0.3)",
        },
        "heat_capacity": {
            "default": 2.0e6,
            "type": "float",
            "gt": 0,
            "range": (1e5, 1e7),
            "why": "solids and liquids hold 1e6-4e6 J/(m3 K) (rubber 2e6, water 4.2e6)",
            "doc": "rho c, volumetric heat capacity of the rubber, J/(m3 K) (1.8-2.2e6)",
        },
        "convection": {
            "default": "mcadams",
            "type": ("mcadams", "given"),
            "doc": "film coefficient of tread and sides: McAdams' forced-convection correlation at the "
            "surface speed, or thermal.h_tread / thermal.h_side as given",
        },
        "h_tread": {
            "default": 60.0,
            "type": "float",
            "ge": 0,
            "range": (0, 1e9),
            "why": "1e9 W/(m2 K) already fixes the surface at ambient; beyond it the film rows swamp the "
            "conduction and the solve loses its digits",
            "doc": "h on the tread (convection = given), W/(m2 K)",
        },
        "h_side": {
            "default": 60.0,
            "type": "float",
            "ge": 0,
            "range": (0, 1e9),
            "why": "1e9 W/(m2 K) already fixes the surface at ambient; beyond it the film rows swamp the "
            "conduction and the solve loses its digits",
            "doc": "h on the side walls (convection = given), W/(m2 K)",
        },
        "h_scale": {
            "default": 1.0,
            "type": "float",
            "ge": 0,
            "range": (0, 100),
            "why": "x100 of forced air convection is boiling water already",
            "doc": "factor on the correlation's h (convection = mcadams), 1",
        },
        "tread_conductance": {
            "default": 0.0,
            "type": "float",
            "ge": 0,
            "range": (0, 1e9),
            "why": "1e9 W/(m2 K) already fixes the surface at ambient; beyond it the film rows swamp the "
            "conduction and the solve loses its digits",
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
            "range": (0, 1e9),
            "why": "1e9 W/(m2 K) already fixes the surface at ambient; beyond it the film rows swamp the "
            "conduction and the solve loses its digits",
            "doc": "conductance rubber/rim -> air through the steel rim and hub (rim = convective), W/(m2 K)",
        },
        "rim_temperature": {
            "default": 25.0,
            "type": "float",
            "gt": -273.15,
            "range": (-60, 200),
            "why": "the rubbery range: above the glass transition (-70 degC for NR) and below reversion and "
            "decomposition (about 200 degC), where the shift law holds",
            "doc": "rim temperature (rim = fixed), degC",
        },
        "shift_law": {
            "default": "wlf",
            "type": ("wlf", "arrhenius", "none"),
            "doc": "temperature shift a_T of the flow coefficient: B/omega becomes (B/omega)/a_T(T)",
        },
        "wlf_c1": {
            "default": 6.14,
            "type": "float",
            "ge": 0,
            "range": (0, 20),
            "why": "C1 = B/(2.303 f) with f the free-volume fraction at T_ref, at least 0.025 (at T_g): C1 <= 17.4",
            "doc": "WLF C1 about reference_temperature, 1",
        },
        "wlf_c2": {
            "default": 146.6,
            "type": "float",
            "gt": 0,
            "range": (10, 500),
            "why": "C2 = f/alpha_f is 51.6 K about T_g and grows by T_ref - T_g about T_ref: at most about "
            "400 K in the temperature range",
            "doc": "WLF C2 about reference_temperature, K",
        },
        "activation_energy": {
            "default": 60.0,
            "type": "float",
            "ge": 0,
            "range": (0, 500),
            "why": "the flow of polymers has 20-200 kJ/mol; past 500 kJ/mol ln a_T overflows in the temperature range",
            "doc": "E_a of the Arrhenius shift (shift_law = arrhenius), kJ/mol",
        },
        "tolerance": {
            "default": 0.1,
            "type": "float",
            "gt": 0,
            "range": (1e-6, 10),
            "why": "1 microkelvin to 10 K",
            "doc": "coupling: stop when the temperature changes by less than this between iterations, K",
        },
        "max_iterations": {
            "default": 20,
            "type": "int",
            "ge": 1,
            "range": (1, 1000),
            "why": "the coupling converges in fewer than 10 iterations: bounds the work",
            "doc": "coupling: fixed-point iterations",
        },
        "relaxation": {
            "default": 1.0,
            "type": "float",
            "gt": 0,
            "le": 1,
            "range": (1e-3, 1),
            "why": "a smaller factor takes more than 1000 iterations per e-fold of the change",
            "doc": "coupling: relaxation factor of each model step of T, T + omega (T_model - T), 1",
        },
        "time_step": {
            "default": 30.0,
            "type": "float",
            "gt": 0,
            "range": (0.01, 86400),
            "why": "0.01 s is a tenth of a revolution at 60 km/h, far below the section's diffusion time "
            "(hours); a day is past any warm-up",
            "doc": "transient: time step (BDF2), s",
        },
        "refresh": {
            "default": 2.0,
            "type": "float",
            "gt": 0,
            "range": (1e-3, 100),
            "why": "a refresh below 1 mK re-solves at every step; above 100 K never",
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
            "range": (2, 1000),
            "why": "the coarsest rung: past 1000 elements along the patch it is no coarse rung",
            "doc": "coarsest rung: elements along the static contact length, 1",
        },
        "elements_per_thickness": {
            "default": 4,
            "type": "int",
            "ge": 1,
            "range": (1, 1000),
            "why": "the coarsest rung: past 1000 elements through the rubber it is no coarse rung",
            "doc": "coarsest rung: radial elements at least (more where they would be over 3x the "
            "circumferential spacing)",
        },
        "elements_per_half_width": {
            "default": 3,
            "type": "int",
            "ge": 1,
            "range": (1, 1000),
            "why": "the coarsest rung: past 1000 elements across the half width it is no coarse rung",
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
