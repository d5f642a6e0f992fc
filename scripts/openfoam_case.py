#!/usr/bin/env python3
"""Independent OpenFOAM (Debian `openfoam`, v1912) reference cases for slosh.

Python 3 standard library only. Two sub-commands:

  write   writes a complete OpenFOAM case directory
  reduce  turns the case's probe output into a small CSV of interface elevations

Cases
-----
molin      Molin et al. (2012) three-layer tank, config/molin_roll.yaml: tank 1.08 x 0.9 m,
           from the bottom dichloromethane 0.157 m, water 0.149 m, cyclohexane 0.333 m, air
           above; harmonic roll theta(t) = theta0 r(t) sin(omega t), theta0 = 1 deg,
           omega = 1.83 rad/s, about the axis through the bottom centre (x 0.54, z 0).
           r(t) is slosh's ramp (src/motion.rs `ramp_factor`, the C1 smoothstep
           r = s^2 (3 - 2 s), s = t / T_r, r = 1 for t >= T_r) applied to the harmonic only.
           config/molin_roll.yaml sets no `motion.ramp_time` (slosh's default is 0, no ramp);
           the ramp used here is the one issue 14 describes, two periods:
           T_r = 2 * 2 pi / omega = 6.867 s. Solver multiphaseInterFoam.
peer_sway  config/peer_sway.yaml: tank 1.08 x 0.6 m, water 0.3 m + air, sway
           x(t) = 0.01 sin(4 t) m (no ramp, as the yaml), 10 s. Solver interFoam.

Geometry and frame
------------------
x along the tank from the left wall, y the (empty) one-cell-thick direction, z up from the
tank bottom; gravity (0 0 -9.81). A positive roll angle turns +z toward +x (right-handed
about +y, as slosh's SPEC / REP-103), so a static positive tilt raises the liquid at the
right wall (x = L).

Motion
------
The whole mesh moves as a rigid body (dynamicMotionSolverFvMesh, motionSolver solidBody):
  molin:     solidBodyMotionFunction tabulated6DoFMotion, CofG (0.54 0 0), a table
             constant/motion.dat of (t ((0 0 0) (0 theta_deg 0))) every 5 ms (OpenFOAM
             interpolates it with splines). A point moves as x' = R(theta)(x - CofG) + CofG.
  peer_sway: solidBodyMotionFunction oscillatingLinearMotion, amplitude (0.01 0 0),
             omega 4  (x' = x + 0.01 sin(4 t)).
Walls use movingWallVelocity. Because the mesh is carried by the tank, every cell keeps its
tank-frame position. The fluid starts at rest relative to the tank (slosh's tank-frame start):
its initial world velocity is the tank's, (0.04 0 0) m/s for the un-ramped peer_sway.

Probes (tank frame)
-------------------
The `probes` function object with `fixedLocations false` and cell interpolation keeps each
probe in the cell it started in, so it samples the tank-frame column. Two full columns of
cell centres bracket each wall probe position (x = 0.02 m and x = L - 0.02 m); linear
interpolation between them gives the value at that x (at dx 0.01 and 0.02 the probe lies on
a cell face, so it is their mean). For each interface the elevation is where the sum of
the volume fractions of the phases below it (free surface: 1 - alpha.air; cyclohexane/water:
alpha.dcm + alpha.water; water/DCM: alpha.dcm) crosses 0.5, interpolated linearly between
cell centres (with s = 1 at the bottom wall and 0 at the top wall). Where a column has more
than one crossing, the one nearest the column-integrated height (sum of s dz) is taken. The
probes write at 50 Hz (writeControl adjustableRunTime, writeInterval 0.02, so the time step
is shortened to land on each sample time).

Usage
-----
  python3 scripts/openfoam_case.py write  --case molin --dx 0.01 --duration 40 --out /tmp/m01
  (cd /tmp/m01 && blockMesh && multiphaseInterFoam)      # or interFoam for peer_sway
  python3 scripts/openfoam_case.py reduce --case-dir /tmp/m01 --csv out.csv
  python3 scripts/openfoam_case.py amplitudes --csv out.csv --window 30 40 --window 0 10
"""

import argparse
import json
import math
import os
import sys

HEADER = """/*--------------------------------*- C++ -*----------------------------------*\\
  Written by slosh scripts/openfoam_case.py for OpenFOAM v1912
\\*---------------------------------------------------------------------------*/
FoamFile
{{
    version     2.0;
    format      ascii;
    class       {cls};
    location    "{loc}";
    object      {obj};
}}
// * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * //

"""

G = 9.81

# name, density kg/m^3, dynamic viscosity Pa s, thickness m -- from the bottom up
MOLIN_LAYERS = [
    ("dcm", 1300.0, 3.9e-4, 0.157),
    ("water", 1000.0, 1.0e-3, 0.149),
    ("cyclohexane", 780.0, 1.014e-3, 0.333),
]
AIR = ("air", 1.2, 1.8e-5)
MOLIN_SIGMA = {
    ("air", "cyclohexane"): 0.00247,
    ("cyclohexane", "water"): 0.0727,
    ("water", "dcm"): 0.0278,
}

CASES = {
    "molin": dict(
        length=1.08, height=0.9, layers=MOLIN_LAYERS, solver="multiphaseInterFoam",
        roll_deg=1.0, omega=1.83, pivot=(0.54, 0.0), ramp_periods=2.0,
        sway=0.0, default_duration=40.0,
        # interfaces reported, name -> phases below it
        interfaces=[
            ("free_surface", ["dcm", "water", "cyclohexane"]),
            ("cyclohexane_water", ["dcm", "water"]),
            ("water_dcm", ["dcm"]),
        ],
    ),
    "peer_sway": dict(
        length=1.08, height=0.6, layers=[("water", 1000.0, 1.0e-3, 0.3)],
        solver="interFoam", sigma=0.0727, roll_deg=0.0, omega=4.0, pivot=(0.54, 0.0),
        ramp_periods=0.0, sway=0.01, default_duration=10.0,
        interfaces=[("free_surface", ["water"])],
    ),
}

PROBE_X_FROM_WALL = 0.02
SAMPLE_DT = 0.02  # 50 Hz


def ramp_factor(t, ramp):
    """slosh's src/motion.rs ramp_factor: C1 smoothstep 0 -> 1 over `ramp` s."""
    if ramp <= 0.0 or t >= ramp:
        return 1.0
    if t <= 0.0:
        return 0.0
    s = t / ramp
    return s * s * (3.0 - 2.0 * s)


def roll_deg_at(c, t):
    ramp = c["ramp_periods"] * 2.0 * math.pi / c["omega"]
    return c["roll_deg"] * ramp_factor(t, ramp) * math.sin(c["omega"] * t)


def fmt(x):
    return "%.10g" % x


def write_file(path, cls, loc, obj, body):
    os.makedirs(os.path.dirname(path), exist_ok=True)
    with open(path, "w") as f:
        f.write(HEADER.format(cls=cls, loc=loc, obj=obj))
        f.write(body)
        f.write("\n// ************************************************************************* //\n")


def grid(c, dx):
    nx = int(round(c["length"] / dx))
    nz = int(round(c["height"] / dx))
    if abs(nx * dx - c["length"]) > 1e-9 or abs(nz * dx - c["height"]) > 1e-9:
        sys.exit("dx %g does not divide the tank %g x %g" % (dx, c["length"], c["height"]))
    return nx, nz


def probe_columns(c, dx):
    """The two cell-centre columns bracketing each wall probe, with linear weights:
    {wall: (xa, xb, wb, x)}, value(x) = (1 - wb) * value(xa) + wb * value(xb)."""
    L = c["length"]
    nx = int(round(L / dx))
    out = {}
    for wall, xp in (("left", PROBE_X_FROM_WALL), ("right", L - PROBE_X_FROM_WALL)):
        ia = int(math.floor(xp / dx - 0.5 + 1e-9))
        ia = min(max(ia, 0), nx - 2)
        xa, xb = (ia + 0.5) * dx, (ia + 1.5) * dx
        wb = min(1.0, max(0.0, (xp - xa) / dx))
        out[wall] = (xa, xb, wb, xp)
    return out


def case_files(args):
    c = CASES[args.case]
    dx = args.dx
    nx, nz = grid(c, dx)
    L, H = c["length"], c["height"]
    dy = dx
    multiphase = c["solver"] == "multiphaseInterFoam"
    files = {}

    # ---------------- mesh
    verts = [(0, 0, 0), (L, 0, 0), (L, dy, 0), (0, dy, 0),
             (0, 0, H), (L, 0, H), (L, dy, H), (0, dy, H)]
    files["system/blockMeshDict"] = ("dictionary", "system", "blockMeshDict", """convertToMeters 1;

vertices
(
%s
);

// local x1 = x, x2 = y (one cell), x3 = z: cell index = i + nx*k
blocks
(
    hex (0 1 2 3 4 5 6 7) (%d 1 %d) simpleGrading (1 1 1)
);

edges ();

boundary
(
    leftWall    { type wall;  faces ((0 4 7 3)); }
    rightWall   { type wall;  faces ((1 2 6 5)); }
    bottomWall  { type wall;  faces ((0 3 2 1)); }
    topWall     { type wall;  faces ((4 5 6 7)); }
    frontAndBack { type empty; faces ((0 1 5 4) (3 7 6 2)); }
);

mergePatchPairs ();
""" % ("\n".join("    (%s %s %s)" % tuple(fmt(v) for v in p) for p in verts), nx, nz))

    # ---------------- phases and initial fractions (exact cell volume fractions)
    layers = c["layers"]
    tops = []
    z = 0.0
    for name, rho, mu, th in layers:
        z += th
        tops.append(z)

    def frac_below(h, k):
        return min(1.0, max(0.0, (h - k * dx) / dx))

    phase_names = [l[0] for l in layers] + [AIR[0]]
    alpha = {p: [] for p in phase_names}
    for k in range(nz):
        below = 0.0
        fr = []
        for h in tops:
            f = frac_below(h, k)
            fr.append(f - below)
            below = f
        fr.append(1.0 - below)
        for p, v in zip(phase_names, fr):
            alpha[p].extend([v] * nx)

    wall_patches = ["leftWall", "rightWall", "bottomWall", "topWall"]

    def scalar_field(name, values, wall_bc):
        vals = "\n".join(fmt(v) for v in values)
        bcs = "".join("    %s\n    {\n%s    }\n" % (w, wall_bc) for w in wall_patches)
        return ("volScalarField", "0", name, """dimensions      [0 0 0 0 0 0 0];

internalField   nonuniform List<scalar>
%d
(
%s
);

boundaryField
{
%s    frontAndBack
    {
        type            empty;
    }
}
""" % (len(values), vals, bcs))

    zg = "        type            zeroGradient;\n"
    if multiphase:
        for p in phase_names:
            files["0/alpha.%s" % p] = scalar_field("alpha.%s" % p, alpha[p], zg)
        files["0/alphas"] = ("volScalarField", "0", "alphas", """dimensions      [0 0 0 0 0 0 0];
internalField   uniform 0;
boundaryField
{
    ".*Wall"     { type zeroGradient; }
    frontAndBack { type empty; }
}
""")
    else:
        files["0/alpha.water"] = scalar_field("alpha.water", alpha["water"], zg)

    moving = not args.no_motion
    wall_u = "movingWallVelocity" if moving else "noSlip"
    # The fluid starts at rest relative to the tank (as slosh's tank-frame particles do), so
    # its world velocity at t = 0 is the tank's: A omega for the un-ramped sway, 0 for the
    # ramped roll (r'(0) = 0). --impulsive-start keeps it at rest in the world instead (the
    # walls then start impulsively, which adds a free oscillation to the response).
    u0 = 0.0
    if moving and c["sway"] != 0.0 and not args.impulsive_start and args.tilt_test is None:
        u0 = c["sway"] * c["omega"] * (1.0 if c["ramp_periods"] == 0.0 else 0.0)
    files["0/U"] = ("volVectorField", "0", "U", """dimensions      [0 1 -1 0 0 0 0];
internalField   uniform (%s 0 0);
boundaryField
{
    ".*Wall"
    {
        type            %s;
%s    }
    frontAndBack { type empty; }
}
""" % (fmt(u0), wall_u, "        value           uniform (0 0 0);\n" if moving else ""))
    files["0/p_rgh"] = ("volScalarField", "0", "p_rgh", """dimensions      [1 -1 -2 0 0 0 0];
internalField   uniform 0;
boundaryField
{
    ".*Wall"
    {
        type            fixedFluxPressure;
        value           uniform 0;
    }
    frontAndBack { type empty; }
}
""")

    # ---------------- constant
    files["constant/g"] = ("uniformDimensionedVectorField", "constant", "g",
                           "dimensions      [0 1 -2 0 0 0 0];\nvalue           (0 0 %s);\n" % fmt(-G))
    files["constant/turbulenceProperties"] = ("dictionary", "constant", "turbulenceProperties",
                                              "simulationType  laminar;\n")
    props = [(n, r, m) for n, r, m, _ in layers] + [AIR]
    if multiphase:
        ph = "".join("""    %s
    {
        transportModel  Newtonian;
        nu              %s;   // mu %s Pa s
        rho             %s;
    }
""" % (n, fmt(m / r), fmt(m), fmt(r)) for n, r, m in props)
        sig = []
        for a in range(len(phase_names)):
            for b in range(a + 1, len(phase_names)):
                pa, pb = phase_names[a], phase_names[b]
                s = MOLIN_SIGMA.get((pa, pb), MOLIN_SIGMA.get((pb, pa), 0.0))
                sig.append("    (%s %s) %s" % (pa, pb, fmt(s)))
        files["constant/transportProperties"] = ("dictionary", "constant", "transportProperties",
                                                 "phases\n(\n%s);\n\nsigmas\n(\n%s\n);\n" % (ph, "\n".join(sig)))
    else:
        (n, r, m), (an, ar, am) = props
        files["constant/transportProperties"] = ("dictionary", "constant", "transportProperties", """phases (%s %s);

%s
{
    transportModel  Newtonian;
    nu              %s;
    rho             %s;
}

%s
{
    transportModel  Newtonian;
    nu              %s;
    rho             %s;
}

sigma           %s;
""" % (n, an, n, fmt(m / r), fmt(r), an, fmt(am / ar), fmt(ar), fmt(c["sigma"])))

    end = args.duration
    if args.tilt_test is not None:
        # frame / sign check: a static tilt, smoothstep-ramped in over 1 s, then held
        c = dict(c)
        roll = lambda t: args.tilt_test * ramp_factor(t, 1.0)
        c["roll_deg"] = args.tilt_test
    else:
        roll = lambda t: roll_deg_at(c, t)
    if moving and c["roll_deg"] != 0.0:
        # table every 5 ms from 0 to end + 1 s (tabulated6DoFMotion refuses times outside it)
        n = int(math.ceil((end + 1.0) / 0.005))
        rows = "\n".join("(%s ((0 0 0) (0 %s 0)))" % (fmt(i * 0.005), "%.9e" % roll(i * 0.005))
                         for i in range(n + 1))
        files["constant/motion.dat"] = (None, None, None, "%d\n(\n%s\n)\n" % (n + 1, rows))
        px, pz = c["pivot"]
        files["constant/dynamicMeshDict"] = ("dictionary", "constant", "dynamicMeshDict", """dynamicFvMesh   dynamicMotionSolverFvMesh;
motionSolverLibs (fvMotionSolvers);
motionSolver    solidBody;
solidBodyMotionFunction tabulated6DoFMotion;
// theta(t) = %g deg * r(t) * sin(%g t), r = smoothstep over %g s; about (%g, *, %g)
CofG            (%s 0 %s);
timeDataFileName "<constant>/motion.dat";
""" % (c["roll_deg"], c["omega"], c["ramp_periods"] * 2 * math.pi / c["omega"], px, pz, fmt(px), fmt(pz)))
    elif moving and c["sway"] != 0.0:
        files["constant/dynamicMeshDict"] = ("dictionary", "constant", "dynamicMeshDict", """dynamicFvMesh   dynamicMotionSolverFvMesh;
motionSolverLibs (fvMotionSolvers);
motionSolver    solidBody;
solidBodyMotionFunction oscillatingLinearMotion;
// x(t) = %g sin(%g t)
amplitude       (%s 0 0);
omega           %s;
""" % (c["sway"], c["omega"], fmt(c["sway"]), fmt(c["omega"])))
    else:
        files["constant/dynamicMeshDict"] = ("dictionary", "constant", "dynamicMeshDict",
                                             "dynamicFvMesh   staticFvMesh;\n")

    # ---------------- system
    cols = probe_columns(c, dx)
    pts = []
    layout = {"case": args.case, "dx": dx, "nz": nz, "height": H, "length": L,
              "walls": {}, "interfaces": c["interfaces"], "fields": []}
    zc = [(k + 0.5) * dx for k in range(nz)]
    for wall in ("left", "right"):
        xa, xb, wb, xp = cols[wall]
        layout["walls"][wall] = {"x": xp, "columns_x": [xa, xb], "weights": [1.0 - wb, wb],
                                 "first_probe": len(pts)}
        for x in (xa, xb):
            for zz in zc:
                pts.append((x, dy / 2, zz))
    if multiphase:
        fields = ["alpha.%s" % p for p in phase_names if p != "air"]
    else:
        fields = ["alpha.water"]
    layout["fields"] = fields
    layout["z"] = zc
    probe_list = "\n".join("            (%s %s %s)" % tuple(fmt(v) for v in p) for p in pts)

    files["system/controlDict"] = ("dictionary", "system", "controlDict", """application     %s;
startFrom       startTime;
startTime       0;
stopAt          endTime;
endTime         %s;
deltaT          0.0005;
writeControl    adjustableRunTime;
writeInterval   %s;
purgeWrite      0;
writeFormat     ascii;
writePrecision  8;
writeCompression off;
timeFormat      general;
timePrecision   8;
runTimeModifiable no;
adjustTimeStep  yes;
maxCo           %s;
maxAlphaCo      %s;
maxDeltaT       %s;

functions
{
    wallColumns
    {
        type            probes;
        libs            (sampling);
        writeControl    adjustableRunTime;
        writeInterval   %s;
        // probes stay in the cell they start in, i.e. move with the tank
        fixedLocations  false;
        interpolationScheme cell;
        fields          (%s);
        probeLocations
        (
%s
        );
    }
}
""" % (c["solver"], fmt(end), fmt(end), fmt(args.max_co), fmt(args.max_co), fmt(args.max_dt),
       fmt(SAMPLE_DT), " ".join(fields), probe_list))

    files["system/fvSchemes"] = ("dictionary", "system", "fvSchemes", """ddtSchemes      { default Euler; }
gradSchemes     { default Gauss linear; }
divSchemes
{
    div(rhoPhi,U)   Gauss linearUpwind grad(U);
    div(phi,alpha)  Gauss vanLeer;
    div(phirb,alpha) Gauss linear;
    div(((rho*nuEff)*dev2(T(grad(U))))) Gauss linear;
}
laplacianSchemes { default Gauss linear corrected; }
interpolationSchemes { default linear; }
snGradSchemes   { default corrected; }
""")
    if multiphase:
        alpha_solver = """    "alpha.*"
    {
        nAlphaSubCycles 2;
        cAlpha          1;
    }
"""
    else:
        alpha_solver = """    "alpha.water.*"
    {
        nAlphaCorr      2;
        nAlphaSubCycles 1;
        cAlpha          1;
        MULESCorr       yes;
        nLimiterIter    5;
        solver          smoothSolver;
        smoother        symGaussSeidel;
        tolerance       1e-8;
        relTol          0;
    }
"""
    files["system/fvSolution"] = ("dictionary", "system", "fvSolution", """solvers
{
%s
    "pcorr.*"
    {
        solver          PCG;
        preconditioner  DIC;
        tolerance       1e-6;
        relTol          0;
    }
    p_rgh
    {
        solver          GAMG;
        smoother        DIC;
        tolerance       1e-8;
        relTol          0.01;
    }
    p_rghFinal
    {
        $p_rgh;
        relTol          0;
    }
    "U.*"
    {
        solver          smoothSolver;
        smoother        symGaussSeidel;
        tolerance       1e-8;
        relTol          0;
    }
}

PIMPLE
{
    momentumPredictor   no;
    nOuterCorrectors    1;
    nCorrectors         3;
    nNonOrthogonalCorrectors 0;
    correctPhi          no;
    moveMeshOuterCorrectors no;
    // closed tank: pressure level fixed at a point in the air near the lid
    pRefPoint           (%s %s %s);
    pRefValue           0;
}

relaxationFactors { equations { ".*" 1; } }
""" % (alpha_solver, fmt(L / 2), fmt(dy / 2), fmt(H - 2 * dx)))

    meta = dict(layout)
    meta.update(solver=c["solver"], duration=end, max_co=args.max_co, max_dt=args.max_dt,
                motion=("none" if not moving else
                        "tabulated6DoFMotion roll %g deg at %g rad/s, ramp %g periods (smoothstep) about (%g, %g)"
                        % (c["roll_deg"], c["omega"], c["ramp_periods"], c["pivot"][0], c["pivot"][1])
                        if c["roll_deg"] else
                        "oscillatingLinearMotion sway %g m at %g rad/s" % (c["sway"], c["omega"])),
                nx=nx, layer_tops=tops, initial_u=u0)
    return files, meta


def cmd_write(args):
    files, meta = case_files(args)
    out = args.out
    os.makedirs(out, exist_ok=True)
    for rel, (cls, loc, obj, body) in files.items():
        p = os.path.join(out, rel)
        if cls is None:
            os.makedirs(os.path.dirname(p), exist_ok=True)
            with open(p, "w") as f:
                f.write(body)
        else:
            write_file(p, cls, loc, obj, body)
    with open(os.path.join(out, "slosh_case.json"), "w") as f:
        json.dump(meta, f, indent=1)
    print("wrote %s case (%s, dx %g, %d x %d cells, %g s) to %s"
          % (args.case, meta["solver"], args.dx, meta["nx"], meta["nz"], args.duration, out))


# ------------------------------------------------------------------ reduce

def read_probe_file(path):
    times, rows = [], []
    with open(path) as f:
        for line in f:
            if line.startswith("#") or not line.strip():
                continue
            v = line.split()
            times.append(float(v[0]))
            rows.append([float(x) for x in v[1:]])
    return times, rows


def find_probe_dir(case_dir):
    base = os.path.join(case_dir, "postProcessing", "wallColumns")
    if not os.path.isdir(base):
        sys.exit("no postProcessing/wallColumns in %s" % case_dir)
    dirs = sorted(os.listdir(base), key=float)
    return [os.path.join(base, d) for d in dirs]


def crossing(s, z, H, dz):
    """Elevation where s (1 below, 0 above) crosses 0.5; nearest the integrated height."""
    zz = [0.0] + list(z) + [H]
    ss = [1.0] + list(s) + [0.0]
    h_int = sum(s) * dz
    best = None
    for k in range(len(zz) - 1):
        a, b = ss[k], ss[k + 1]
        if a >= 0.5 > b:
            zc = zz[k] + (a - 0.5) / (a - b) * (zz[k + 1] - zz[k])
            if best is None or abs(zc - h_int) < abs(best - h_int):
                best = zc
    return best, h_int


def cmd_reduce(args):
    with open(os.path.join(args.case_dir, "slosh_case.json")) as f:
        meta = json.load(f)
    nz, H, dz = meta["nz"], meta["height"], meta["dx"]
    z = meta["z"]
    data = {}
    for fld in meta["fields"]:
        times, rows = [], []
        for d in find_probe_dir(args.case_dir):
            p = os.path.join(d, fld)
            if os.path.exists(p):
                t, r = read_probe_file(p)
                # a restart directory supersedes overlapping times
                while times and t and times[-1] >= t[0]:
                    times.pop()
                    rows.pop()
                times += t
                rows += r
        data[fld] = (times, rows)
    times = data[meta["fields"][0]][0]
    cols = ["t"]
    for wall in ("left", "right"):
        for name, _ in meta["interfaces"]:
            cols.append("%s/%s" % (wall, name))
    out_rows = []
    max_dev = 0.0
    for it, t in enumerate(times):
        row = [t]
        for wall in ("left", "right"):
            w = meta["walls"][wall]
            i0 = w["first_probe"]
            for name, below in meta["interfaces"]:
                s = []
                for k in range(nz):
                    acc = 0.0
                    for col in (0, 1):
                        j = i0 + col * nz + k
                        acc += w["weights"][col] * sum(data["alpha.%s" % p][1][it][j] for p in below)
                    s.append(min(1.0, max(0.0, acc)))
                zc, h_int = crossing(s, z, H, dz)
                if zc is None:
                    zc = h_int
                max_dev = max(max_dev, abs(zc - h_int))
                row.append(zc)
        out_rows.append(row)
    os.makedirs(os.path.dirname(os.path.abspath(args.csv)), exist_ok=True)
    with open(args.csv, "w") as f:
        f.write(",".join(cols) + "\n")
        for r in out_rows:
            f.write("%.4f," % r[0] + ",".join("%.6f" % v for v in r[1:]) + "\n")
    print("wrote %d samples (%s) to %s" % (len(out_rows), ", ".join(cols[1:]), args.csv))
    print("max |0.5-crossing - column-integrated height| = %.2f mm" % (1e3 * max_dev))
    for lo, hi in ((0.0, 10.0), (30.0, 40.0), (0.0, 1e9)):
        sel = [r for r in out_rows if lo - 1e-9 <= r[0] <= hi + 1e-9]
        if len(sel) < 2:
            continue
        parts = []
        for ci, name in enumerate(cols[1:], start=1):
            v = [r[ci] for r in sel]
            parts.append("%s %.1f" % (name, 1e3 * (max(v) - min(v)) / 2))
        print("half peak-to-peak (mm) %g-%g s: %s" % (sel[0][0], sel[-1][0], "; ".join(parts)))


def cmd_amplitudes(args):
    with open(args.csv) as f:
        cols = f.readline().strip().split(",")
        rows = [[float(v) for v in line.split(",")] for line in f if line.strip()]
    wins = args.window or [[0.0, 10.0], [30.0, 40.0]]
    print("| window (s) | " + " | ".join(cols[1:]) + " |")
    print("|---" * len(cols) + "|")
    for lo, hi in wins:
        sel = [r for r in rows if lo - 1e-9 <= r[0] <= hi + 1e-9]
        if len(sel) < 2:
            continue
        amp = ["%.1f" % (1e3 * (max(r[i] for r in sel) - min(r[i] for r in sel)) / 2)
               for i in range(1, len(cols))]
        print("| %g-%g | %s |" % (lo, hi, " | ".join(amp)))
    print("(half peak-to-peak, mm)")


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = ap.add_subparsers(dest="cmd", required=True)
    w = sub.add_parser("write", help="write an OpenFOAM case directory")
    w.add_argument("--case", choices=sorted(CASES), required=True)
    w.add_argument("--dx", type=float, default=0.02, help="square cell size, m (0.02 or 0.01)")
    w.add_argument("--duration", type=float, default=None, help="simulated s (default: the case's)")
    w.add_argument("--out", required=True, help="case directory to write")
    w.add_argument("--no-motion", action="store_true", help="tank at rest (static mesh)")
    w.add_argument("--tilt-test", type=float, default=None, metavar="DEG",
                   help="check only: replace the roll by a static tilt ramped in over 1 s")
    w.add_argument("--impulsive-start", action="store_true",
                   help="fluid at rest in the world at t = 0 (default: at rest in the tank)")
    w.add_argument("--max-co", type=float, default=0.5, help="maxCo and maxAlphaCo")
    w.add_argument("--max-dt", type=float, default=0.005, help="maxDeltaT, s")
    r = sub.add_parser("reduce", help="probe output -> CSV of interface elevations")
    r.add_argument("--case-dir", required=True)
    r.add_argument("--csv", required=True)
    a = sub.add_parser("amplitudes", help="half peak-to-peak (mm) of a reduced CSV per window")
    a.add_argument("--csv", required=True)
    a.add_argument("--window", type=float, nargs=2, action="append", metavar=("T0", "T1"))
    args = ap.parse_args()
    if args.cmd == "amplitudes":
        cmd_amplitudes(args)
        return
    if args.cmd == "write":
        if args.duration is None:
            args.duration = CASES[args.case]["default_duration"]
        cmd_write(args)
    else:
        cmd_reduce(args)


if __name__ == "__main__":
    main()
