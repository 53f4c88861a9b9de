"""What pyproject.toml cannot say: the package list (service/ is installed as
pkmcheck_service) and the optional compiled word scan and enclosures.

Everything else about the distribution is in pyproject.toml.
"""

from setuptools import Extension, find_packages, setup

setup(
    packages=[
        *find_packages("src"),
        "pkmcheck.kinematics.presets",  # data only (the zone presets): no __init__.py
        "pkmcheck_service",
        *(f"pkmcheck_service.{name}" for name in find_packages("service")),
        "pkmcheck_service.static",  # data only (the page)
    ],
    # The word scan of the vectorized interpreter path in C (src/pkmcheck/gcode/_wordscan.c):
    # optional, so that an install without a C compiler or Python's headers still works
    # and runs the same scan in numpy (pkmcheck.gcode.words), about ten times slower.
    ext_modules=[
        Extension(
            "pkmcheck.gcode._wordscan",
            ["src/pkmcheck/gcode/_wordscan.c"],
            optional=True,
        ),
        # The enclosures of the validation in C (src/pkmcheck/validate/_enclose.c): as
        # optional; without it the numpy functions of pkmcheck.validate.enclose compute
        # the same enclosures, several times slower on a small program. No contraction
        # of a*b + c into fused multiply-adds: the C follows the numpy expressions'
        # roundings operation by operation. Its margin rows and parameter order are the
        # generated _checks.h (scripts/gen_checks.py, from pkmcheck.checks); its parts are
        # the _enclose_*.h it includes, one translation unit.
        Extension(
            "pkmcheck.validate._enclose",
            ["src/pkmcheck/validate/_enclose.c"],
            depends=[
                "src/pkmcheck/validate/_checks.h",
                *(f"src/pkmcheck/validate/_enclose_{part}.h"
                  for part in ("intervals", "ranges", "points", "fast")),
            ],
            extra_compile_args=["-ffp-contract=off"],
            optional=True,
        ),
        # The certified joint peaks' fast pass on lines and circular arcs in C
        # (src/pkmcheck/planner/_lines.c): optional; without it the numpy bisection of
        # pkmcheck.planner.joints encloses those pieces too.
        Extension(
            "pkmcheck.planner._lines",
            ["src/pkmcheck/planner/_lines.c"],
            depends=["src/pkmcheck/planner/_params.h", "src/pkmcheck/_buffer.h"],
            extra_compile_args=["-ffp-contract=off"],
            optional=True,
        ),
        # The certified joint peaks' bisection of lines and arcs in C
        # (src/pkmcheck/planner/_bisect.c): optional; without it the numpy bisection of
        # pkmcheck.planner.joints, which it follows operation by operation, runs.
        Extension(
            "pkmcheck.planner._bisect",
            ["src/pkmcheck/planner/_bisect.c"],
            depends=["src/pkmcheck/planner/_params.h", "src/pkmcheck/_buffer.h"],
            extra_compile_args=["-ffp-contract=off"],
            optional=True,
        ),
        # The G64 chain's junctions, look-ahead, trapezoids and timeline pieces in C
        # (src/pkmcheck/planner/_chain.c): optional; without it the numpy functions of
        # pkmcheck.planner.blend, .lookahead and .chain, which it follows operation by
        # operation, give the same bits.
        Extension(
            "pkmcheck.planner._chain",
            ["src/pkmcheck/planner/_chain.c"],
            depends=["src/pkmcheck/_buffer.h"],
            extra_compile_args=["-ffp-contract=off"],
            optional=True,
        ),
        # The interpreter's merging of nearly collinear moves in G64 Q in C
        # (src/pkmcheck/planner/_naivecam.c): optional; without it the scan of
        # pkmcheck.planner.naivecam gives the same segments.
        Extension(
            "pkmcheck.planner._naivecam",
            ["src/pkmcheck/planner/_naivecam.c"],
            depends=["src/pkmcheck/_buffer.h"],
            extra_compile_args=["-ffp-contract=off"],
            optional=True,
        ),
        # The Orthoglide's singular values and legs' boxes in C
        # (src/pkmcheck/mechanisms/_orthoglide.c): optional; without it LAPACK's batched
        # SVD gives the same singular values to a few units of the last bit, five times
        # slower, and numpy the same boxes, the same bits.
        Extension(
            "pkmcheck.mechanisms._orthoglide",
            ["src/pkmcheck/mechanisms/_orthoglide.c"],
            depends=["src/pkmcheck/_buffer.h", "src/pkmcheck/_jacobi3.h",
                     "src/pkmcheck/_orthoglide_legs.h"],
            extra_compile_args=["-ffp-contract=off"],
            optional=True,
        ),
        # The Orthoglide's fast pass in C (src/pkmcheck/validate/_spatial.c): the tiles'
        # enclosures and the lookup of the straight motions; optional, the numpy fast
        # pass of pkmcheck.validate.spatial_fast does the same without it.
        Extension(
            "pkmcheck.validate._spatial",
            ["src/pkmcheck/validate/_spatial.c"],
            depends=["src/pkmcheck/_buffer.h", "src/pkmcheck/_jacobi3.h",
                     "src/pkmcheck/_orthoglide_legs.h"],
            extra_compile_args=["-ffp-contract=off"],
            optional=True,
        ),
    ],
)
