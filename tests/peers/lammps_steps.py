# LAMMPS bpm/rotational on bpmcal's own specimen, for a fixed number of steps: the throughput anchor.
# usage: venv/bin/python lammps_steps.py PACKING BONDS STEPS DT OUT_JSON
#   PACKING: x y z r [m] per line (bpmcal export), loading axis y; BONDS: i j per line (0-based).
# LAMMPS carries exactly bpmcal's bond list (an explicit Bonds section) with one bond type: a
# parallel-bond recipe on the mean of the pairs' smaller radii (A, I, J; kn = E A / r0 by
# `normalize yes`; stiffnesses for a throughput anchor, not a calibrated model), the time step bpmcal chose for the same specimen, Hooke contacts, two plane platens normal
# to y (the top one moving at 0.25 m/s) and Cundall damping 0.7, one MPI rank. The bonds are
# made unbreakable in the timed window (strengths 1 GPa; the failure test still runs), so both
# codes carry every bond throughout: this measures a step, not a test. Setup is not timed.
import json, math, sys, time
from lammps import lammps, LMP_STYLE_GLOBAL, LMP_TYPE_SCALAR

pack, bondfile, nsteps, dt, outjson = sys.argv[1], sys.argv[2], int(sys.argv[3]), float(sys.argv[4]), sys.argv[5]
E, KSR, RHO, SIGT, COH, VEL = 20.76e9, 0.25, 2750.0, 1e9, 1e9, 0.25
spheres = [tuple(map(float, l.split()[:4])) for l in open(pack) if l.strip()]
pairs = [tuple(map(int, l.split()[:2])) for l in open(bondfile) if l.strip()]
x = [s[:3] for s in spheres]
r = [s[3] for s in spheres]
rb = sum(min(r[i], r[j]) for i, j in pairs) / len(pairs)
L = sum(math.dist(x[i], x[j]) for i, j in pairs) / len(pairs)
A, I, J = math.pi * rb**2, math.pi * rb**4 / 4, math.pi * rb**4 / 2
kr, ks, kt, kb = E * A, KSR * E * A, KSR * E * J / L, E * I / L
frc, fsc, ttc, tbc = SIGT * A, COH * A, COH * J / rb, SIGT * I / rb
lo = [min(p[k] for p in x) - 0.006 for k in range(3)]
hi = [max(p[k] for p in x) + 0.006 for k in range(3)]
data = outjson + '.data'
with open(data, 'w') as f:
    f.write('bpmcal specimen\n\n%d atoms\n%d bonds\n1 atom types\n1 bond types\n\n' % (len(x), len(pairs)))
    for k, axis in enumerate('xyz'):
        f.write('%.9e %.9e %slo %shi\n' % (lo[k], hi[k], axis, axis))
    f.write('\nAtoms # bpm/sphere\n\n')
    for i, (p, ri) in enumerate(zip(x, r)):
        f.write('%d 1 1 %.9e %.3f %.9e %.9e %.9e\n' % (i + 1, 2 * ri, RHO, p[0], p[1], p[2]))
    f.write('\nBonds\n\n')
    for k, (i, j) in enumerate(pairs):
        f.write('%d 1 %d %d\n' % (k + 1, i + 1, j + 1))
kn = E * sum(r) / len(r)
lmp = lammps(cmdargs=['-log', 'none', '-screen', 'none', '-nocite'])
C = lmp.command
C('units si'); C('atom_style bpm/sphere'); C('boundary f f f'); C('newton on off')
C('comm_modify vel yes cutoff 0.007')
C('special_bonds lj 0 1 1 coul 1 1 1')
C('read_data %s extra/special/per/atom 40' % data)
C('neighbor 0.0004 bin'); C('neigh_modify every 1 delay 0 check yes')
C('pair_style granular')
C('pair_coeff * * hooke %g 0 tangential linear_history %g 0.5 0.5 damping mass_velocity' % (kn, KSR * kn))
C('bond_style bpm/rotational smooth no normalize yes')
C('bond_coeff 1 %g %g %g %g %g %g %g %g 0 0 0 0' % (kr, ks, kt, kb, frc, fsc, ttc, tbc))
C('fix integ all nve/bpm/sphere')
C('fix damp all damping/cundall 0.7 0.7')
ymax = max(p[1] + ri for p, ri in zip(x, r)); ymin = min(p[1] - ri for p, ri in zip(x, r))
C('variable dy equal -%g*time' % VEL)
C('region rtop plane 0 %.9e 0 0 -1 0 side in move NULL v_dy NULL units box' % ymax)
C('region rbot plane 0 %.9e 0 0 1 0 side in units box' % ymin)
wall = 'granular hooke %g 0 tangential linear_nohistory 0.5 0.0 damping mass_velocity' % kn
C('fix wtop all wall/gran/region %s region rtop contacts' % wall)
C('fix wbot all wall/gran/region %s region rbot contacts' % wall)
C('timestep %.9e' % dt)
C('thermo 0'); C('thermo_modify lost ignore lost/bond ignore')
C('compute nb all nbond/atom'); C('compute nbt all reduce sum c_nb')
C('compute ft all reduce sum f_wtop[3]')
C('run 0')
t0 = time.time()
C('run %d pre no post no' % nsteps)
wall_s = time.time() - t0
bonds_end = lmp.extract_compute('nbt', LMP_STYLE_GLOBAL, LMP_TYPE_SCALAR) / 2
force_top = -lmp.extract_compute('ft', LMP_STYLE_GLOBAL, LMP_TYPE_SCALAR)
res = dict(engine='lammps', version=str(lmp.version()), model='bpm/rotational smooth=no', threads=1,
           particles=len(x), bonds=len(pairs), bonds_end=bonds_end,
           particles_end=lmp.get_natoms(), force_top_end_N=force_top, steps=nsteps, dt=dt, wall_s=wall_s,
           particle_steps_per_s=len(x) * nsteps / wall_s)
json.dump(res, open(outjson, 'w'))
print('RESULT ' + json.dumps(res))
lmp.close()
