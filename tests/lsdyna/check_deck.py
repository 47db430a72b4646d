"""Checks bpmcal's LS-DYNA decks with Ansys' keyword library (ansys-dyna-core, pinned in
requirements.txt), which is generated from LS-DYNA's keyword database.

    python check_deck.py BPMCAL DECK CONFIG WORK

1. DECK (written by `bpmcal export CONFIG --lsdyna`) loads with no warning and no unread
   keyword, and every field bpmcal sets reads back, by the library's field names, at the
   value CONFIG gives (in the deck's units: mm, ms, kg, kN, GPa).
2. A deck written by the library itself is read by `BPMCAL import-k` to the same values.

Exits non-zero with every failed check listed.
"""

import math
import subprocess
import sys
import tomllib
import warnings
from pathlib import Path

from ansys.dyna.core import Deck, keywords as kwd

failures = []


def same(what, got, want, rel=1e-4):
    """Records a failure unless `got` equals `want` (to `rel` for reals: a 10-character field
    holds 5 significant digits or more)."""
    try:
        ok = (
            math.isclose(float(got), float(want), rel_tol=rel, abs_tol=1e-12)
            if isinstance(want, (int, float)) and not isinstance(want, bool)
            else got == want
        )
    except (TypeError, ValueError):
        ok = False
    if not ok:
        failures.append(f"{what}: deck has {got!r}, bpmcal config {want!r}")


def one(deck, name):
    found = [k for k in deck.keywords if type(k).__name__ == name]
    if len(found) != 1:
        failures.append(f"{name}: {len(found)} keywords, expected 1")
        return None
    return found[0]


def check_export(path, cfg):
    text = Path(path).read_text()
    deck = Deck()
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        result = deck.loads(text)
    for w in caught:
        if not issubclass(w.category, ResourceWarning):
            failures.append(f"load warning: {w.message}")
    unread = getattr(result, "_unprocessed_keywords", [])
    if unread:
        failures.append(f"keywords the library did not read: {unread}")

    b, c, p, m = cfg["bond"], cfg["contact"], cfg["platen"], cfg["material"]
    bond = one(deck, "DefineDeBond")
    if bond is not None:
        same("DEFINE_DE_BOND STYPE", bond.stype, 3)
        same("DEFINE_DE_BOND BDFORM", bond.bdform, 1)
        same("PBN [GPa]", bond.pbn, b["pbn"])
        same("PBS", bond.pbs, b["pbs"])
        same("PBN_S [GPa]", bond.pbn_s, b["pbn_s"] / 1e3)
        same("PBS_S [GPa]", bond.pbs_s, b["pbs_s"] / 1e3)
        same("SFA", bond.sfa, b["sfa"])
        same("ALPHA", bond.alpha, b["alpha"])
        same("MAXGAP [mm]", bond.maxgap, b["maxgap"])
    ctl = one(deck, "ControlDiscreteElement")
    if ctl is not None:
        same("NDAMP", ctl.ndamp, c["ndamp"])
        same("TDAMP", ctl.tdamp, c["tdamp"])
        same("FRICS (DES-DES)", ctl.frics, c["fric"])
        same("FRICR", ctl.fricr, c["fricr"])
        same("NORMK", ctl.normk, c["normk"])
        same("SHEARK", ctl.sheark, c["sheark"])
        same("IGNORE", ctl.ignore, c["ignore"])
        same("NBUF", ctl.nbuf, 6)
        same("PARALLEL", ctl.parallel, c["parallel"])
    cpl = one(deck, "DefineDeToSurfaceCoupling")
    if cpl is not None:
        same("coupling SLAVE (DES part)", cpl.slave, 1)
        same("coupling STYPE (part)", cpl.stype, 3)
        same("coupling MASTER (platen part set)", cpl.master, 1)
        same("coupling MTYPE (part set)", cpl.mtype, 0)
        same("coupling FRICS", cpl.frics, p["fric"])
        same("coupling FRICD", cpl.fricd, p["fricr"])
        same("coupling DAMP", cpl.damp, p["damp"])
        same("coupling SFP", cpl.sfp, p["sfp"])
        same("coupling SFT", cpl.sft, 1.0)
    mat = one(deck, "MatElastic")
    if mat is not None:
        same("DES MAT_ELASTIC RO [kg/mm3]", mat.ro, m["density_g_cm3"] * 1e-6)
        same("DES MAT_ELASTIC E [GPa]", mat.e, m["youngs_modulus_gpa"])
        same("DES MAT_ELASTIC PR", mat.pr, m["poisson_ratio"])

    # Parts: the DES disc and two rigid platens, one in the coupling's part set.
    parts = {}
    for k in deck.keywords:
        if type(k).__name__ == "Part":
            for _, row in k.parts.iterrows():
                parts[int(row["pid"])] = int(row["mid"])
    same("part ids", sorted(parts), [1, 2, 3])
    rigid = {int(k.mid): k for k in deck.keywords if type(k).__name__ == "MatRigid"}
    both = cfg["loading"].get("moving", "top") == "both"
    for pid, con1 in [(2, 6), (3, 6 if both else 7)]:
        r = rigid.get(parts.get(pid))
        if r is None:
            failures.append(f"platen part {pid} has no MAT_RIGID")
            continue
        same(f"platen {pid} CMO", r.cmo, 1)
        same(f"platen {pid} CON1", r.con1, con1)
        same(f"platen {pid} CON2", r.con2, 7)
        same(f"platen {pid} E [GPa]", r.e, p["youngs_modulus_gpa"])
    pset = one(deck, "SetPartList")
    if pset is not None:
        same("platen part set", sorted(int(x) for x in pset.parts.data if x == x), [2, 3])

    # Loading: velocity curve at the config's speed, the top platen down along y.
    v = cfg["loading"]["velocity_m_s"]
    curve = one(deck, "DefineCurve")
    motions = [k for k in deck.keywords if type(k).__name__ == "BoundaryPrescribedMotionRigid"]
    same("prescribed motions", len(motions), 2 if both else 1)
    for mo in motions:
        same(f"motion of part {mo.pid} DOF", mo.dof, 2)
        same(f"motion of part {mo.pid} VAD (velocity)", mo.vad, 0)
    top = [mo for mo in motions if mo.pid == 2]
    if top:
        same("top platen speed factor", top[0].sf, -0.5 if both else -1.0)
    if curve is not None:
        same("speed plateau [mm/ms]", curve.curves["o1"].iloc[-1], v)
    term = one(deck, "ControlTermination")
    if term is not None:
        l = cfg["loading"]
        same("ENDTIM [ms]", term.endtim, 2 * l["ramp_mm"] / v + l["max_displacement_mm"] / v, 1e-5)

    # The spheres: radius within the config's range, mass density x volume, inertia
    # inertia_scale x 2/5 m r^2, each on a node inside the platens.
    rho = m["density_g_cm3"] * 1e-6
    scale = cfg["numerics"].get("inertia_scale", 1.0)
    spheres = [k for k in deck.keywords if type(k).__name__ == "ElementDiscreteSphere"]
    nodes = one(deck, "Node")
    if not spheres or nodes is None:
        failures.append("no spheres or no nodes")
        return
    xyz = {int(r.nid): (r.x, r.y, r.z) for r in nodes.nodes.itertuples()}
    s = cfg["specimen"]
    for e in spheres:
        r = e.radii
        if not s["r_min_mm"] - 1e-6 <= r <= s["r_max_mm"] + 1e-6:
            failures.append(f"sphere {e.nid}: radius {r} outside {s['r_min_mm']}-{s['r_max_mm']} mm")
        same(f"sphere {e.nid} PID", e.pid, 1)
        same(f"sphere {e.nid} mass [kg]", e.mass, rho * 4 / 3 * math.pi * r**3, 1e-4)
        same(f"sphere {e.nid} inertia [kg mm2]", e.inertia, scale * 0.4 * e.mass * r * r, 1e-4)
        if e.nid not in xyz:
            failures.append(f"sphere {e.nid} has no node")
    ys = [xyz[e.nid][1] for e in spheres if e.nid in xyz]
    reach = max(ys) - min(ys) + 2 * s["r_max_mm"]
    if not 0.8 * s["diameter_mm"] <= reach <= 1.05 * s["diameter_mm"]:
        failures.append(f"the spheres span {reach:.2f} mm along y, the disc is {s['diameter_mm']} mm")
    print(f"export: {len(spheres)} spheres, {len(nodes.nodes)} nodes, {len(deck.keywords)} keywords")


def check_import(bpmcal, work, base):
    """A deck written by the library, read back by bpmcal import-k."""
    want = dict(
        pbn=31.5, pbs=0.3, pbn_s=0.0215, pbs_s=0.0412, sfa=1.21, alpha=0.4, maxgap=-0.6,
        ndamp=0.6, tdamp=0.02, frics=0.8, fricr=0.7, normk=0.05, sheark=0.35, ignore=1,
        parallel=1, cfrics=0.3, cfricd=0.1, damp=0.4, sfp=2.75, ro=2.65e-6, e=31.0, pr=0.22,
    )
    deck = Deck()
    b = kwd.DefineDeBond(sid=1, stype=3, bdform=1)
    for f in ("pbn", "pbs", "pbn_s", "pbs_s", "sfa", "alpha", "maxgap"):
        setattr(b, f, want[f])
    c = kwd.ControlDiscreteElement()
    for f in ("ndamp", "tdamp", "frics", "fricr", "normk", "sheark", "ignore", "parallel"):
        setattr(c, f, want[f])
    cp = kwd.DefineDeToSurfaceCoupling(slave=1, master=1, stype=3, mtype=0)
    cp.frics, cp.fricd, cp.damp, cp.sfp = want["cfrics"], want["cfricd"], want["damp"], want["sfp"]
    deck.extend([b, c, cp, kwd.MatElastic(mid=4, ro=want["ro"], e=want["e"], pr=want["pr"])])
    # A DES part 7 of material 4 with two spheres, as any deck would have them.
    spheres = (
        "*PART\nrock\n         7         1         4\n"
        "*ELEMENT_DISCRETE_SPHERE\n         1         7   6.0e-05   8.0e-05      1.65\n"
        "*ELEMENT_DISCRETE_SPHERE\n         2         7   7.0e-05   9.0e-05      2.05\n"
    )
    text = deck.write()
    text = text.replace("*END", spheres + "*END") if "*END" in text else text + "\n" + spheres
    path = Path(work) / "library.k"
    path.write_text(text)
    run = subprocess.run([bpmcal, "import-k", str(path), "--base", base], capture_output=True, text=True)
    if run.returncode != 0:
        failures.append(f"import-k failed on the library's deck: {run.stderr.strip()}")
        return
    got = tomllib.loads(run.stdout)
    gb, gc, gp, gm = got["bond"], got["contact"], got["platen"], got["material"]
    for f in ("pbn", "pbs", "sfa", "alpha", "maxgap"):
        same(f"import-k bond.{f}", gb[f], want[f])
    same("import-k bond.pbn_s [MPa]", gb["pbn_s"], want["pbn_s"] * 1e3)
    same("import-k bond.pbs_s [MPa]", gb["pbs_s"], want["pbs_s"] * 1e3)
    for f, k in (("ndamp", "ndamp"), ("tdamp", "tdamp"), ("fric", "frics"), ("fricr", "fricr"),
                 ("normk", "normk"), ("sheark", "sheark"), ("ignore", "ignore"), ("parallel", "parallel")):
        same(f"import-k contact.{f}", gc[f], want[k])
    same("import-k platen.fric", gp["fric"], want["cfrics"])
    same("import-k platen.fricr", gp["fricr"], want["cfricd"])
    same("import-k platen.damp", gp["damp"], want["damp"])
    same("import-k platen.sfp", gp["sfp"], want["sfp"])
    same("import-k material.density_g_cm3", gm["density_g_cm3"], want["ro"] * 1e6)
    same("import-k material.youngs_modulus_gpa", gm["youngs_modulus_gpa"], want["e"])
    same("import-k material.poisson_ratio", gm["poisson_ratio"], want["pr"])
    same("import-k specimen.r_min_mm", got["specimen"]["r_min_mm"], 1.65)
    same("import-k specimen.r_max_mm", got["specimen"]["r_max_mm"], 2.05)
    print("import-k: the library's deck read back")


def main():
    bpmcal, deck, config, work = sys.argv[1:5]
    cfg = tomllib.loads(Path(config).read_text())
    check_export(deck, cfg)
    check_import(bpmcal, work, config)
    if failures:
        failures.insert(0, f"{len(failures)} checks failed")
        print("\n".join(["FAILED:"] + failures[:60]))
        sys.exit(1)
    print("all checks passed")


if __name__ == "__main__":
    main()
