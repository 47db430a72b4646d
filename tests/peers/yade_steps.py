# Yade JCFpm on bpmcal's own specimen, for a fixed number of steps: the throughput anchor.
# usage: yade -n -x -jN yade_steps.py PACKING BONDS STEPS OUT_JSON
#   PACKING: x y z r [m] per line (bpmcal export), loading axis y; BONDS: i j per line.
# Bonds are made by JCFpm at the first step with a detection factor that reaches every listed
# pair, then every cohesive interaction not in the list is erased, so Yade carries exactly
# bpmcal's bond set. Materials follow shared/peers/yade/brazil.py (JCFpm has no bond moments).
import sys, time, math, json
from yade import utils
packfile, bondfile, nsteps, outjson = sys.argv[1], sys.argv[2], int(sys.argv[3]), sys.argv[4]
E, ksr, rho = 20.76e9, 0.25, 2750.
sigt, coh, phi = 10e6, 10e6, math.radians(30)
vel = 0.25
spheres = [tuple(map(float, l.split()[:4])) for l in open(packfile) if l.strip()]
pairs = set(tuple(sorted(map(int, l.split()[:2]))) for l in open(bondfile) if l.strip())
reach = max(math.dist(spheres[i][:3], spheres[j][:3]) / (spheres[i][3] + spheres[j][3]) for i, j in pairs)
factor = 1.01 * max(reach, 1.0)
rock = O.materials.append(JCFpmMat(type=1, young=E, poisson=ksr, frictionAngle=phi, residualFrictionAngle=phi,
                                   density=rho, tensileStrength=sigt, cohesion=coh, label='rock'))
plat = O.materials.append(FrictMat(young=200e9, poisson=0.3, frictionAngle=0.0, density=7000., label='platen'))
ids = [O.bodies.append(utils.sphere((x, y, z), r, material=rock)) for x, y, z, r in spheres]
ymax = max(y + r for x, y, z, r in spheres); ymin = min(y - r for x, y, z, r in spheres)
top = O.bodies.append(utils.wall((0, ymax, 0), axis=1, sense=-1, material=plat))
bot = O.bodies.append(utils.wall((0, ymin, 0), axis=1, sense=1, material=plat))
O.bodies[top].state.vel = Vector3(0, -vel, 0)
O.engines = [
    ForceResetter(),
    InsertionSortCollider([Bo1_Sphere_Aabb(aabbEnlargeFactor=factor, label='bo1s'), Bo1_Wall_Aabb()]),
    InteractionLoop(
        [Ig2_Sphere_Sphere_ScGeom(interactionDetectionFactor=factor, label='ig2ss'), Ig2_Wall_Sphere_ScGeom()],
        [Ip2_JCFpmMat_JCFpmMat_JCFpmPhys(cohesiveTresholdIteration=1, label='ip2'), Ip2_FrictMat_FrictMat_FrictPhys()],
        [Law2_ScGeom_JCFpmPhys_JointedCohesiveFrictionalPM(label='law'), Law2_ScGeom_FrictPhys_CundallStrack()]),
    NewtonIntegrator(damping=0.5),
]
O.dt = 0.5 * utils.PWaveTimeStep()
vel0 = O.bodies[top].state.vel
O.bodies[top].state.vel = Vector3(0, 0, 0)
O.step()  # bonding step, not timed
extra = [(i.id1, i.id2) for i in O.interactions
         if isinstance(i.phys, JCFpmPhys) and i.phys.isCohesive and tuple(sorted((i.id1, i.id2))) not in pairs]
for a, b in extra:
    O.interactions.erase(a, b)
bo1s.aabbEnlargeFactor = 1.0; ig2ss.interactionDetectionFactor = 1.0
bonds = sum(1 for i in O.interactions if isinstance(i.phys, JCFpmPhys) and i.phys.isCohesive)
O.bodies[top].state.vel = vel0
t0 = time.time()
O.run(nsteps, True)
wall = time.time() - t0
res = dict(engine='yade', model='JCFpm', threads=O.numThreads, particles=len(ids), bonds=bonds,
           bonds_listed=len(pairs), steps=nsteps, dt=O.dt, wall_s=wall,
           particle_steps_per_s=len(ids) * nsteps / wall)
json.dump(res, open(outjson, 'w'))
print('RESULT ' + json.dumps(res))
