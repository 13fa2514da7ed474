"""The paper's Table 1, side by side: assembly-pose search on the bundled peg-and-hole pair.

    python bench/assembly.py [--runs 10] [--loop-runs 10] [--workers 2] [--sample peg_hole]
                             [--candidates N] [--scaling-targets 3000] [--quick]

Scenarios, as issue 5 defines them, for each method separately (each timed --runs times, mean
and median printed next to the paper's figures):

  (i)   one candidate orientation known to have a solution *for the method timed*: the first
        candidate (index order) on which that method, run on that candidate alone, succeeds;
  (ii)  a candidate list whose first 9 have no solution for the method (the first 9 that pass
        the side constraint, so that each costs real work) and whose 10th is its (i);
  (iii) Method 3 (exhaustive) over all 336 rotations, on 1 and on --workers workers (the two
        alternate run by run; the CPU time of the process is printed beside the wall time, so
        that a run the machine's other load kept on one core shows as CPU ~ wall).

When a method succeeds on no candidate at all (Method 1 on this pair), its (i) and (ii) use
Method 2's candidate, are marked "(no Method-1 solution exists)", and the bench prints why:
which right grasp Method 1 commits to per orientation and which pair test then fails.

The baseline ("Python loop") is each method written the way the authors' Python framework
does it: a per-candidate Python loop over the single-query API, one query per call
(dualasm.Scene.check_hand / check_hand_pairs / is_valid with one pose or state,
IkSolver.solve with one target), nothing cached across candidates. For every candidate it
redoes, per grasp, the hand checks at the table (grasp, pre-grasp) and at the assembly and
pre-assembly poses, and the IK at pre-grasp, grasp, assembly and pre-assembly; within one
candidate each grasp's checks and IK run at most once (Method 2's double loop reuses the
left arm's answers from one right grasp to the next). Method 1 follows the paper's
interleaved order (hand checks and IK pose by pose, the first right grasp that passes all
four is kept, then the left arm against it); Method 2 and Method 3 build the hand-check lists
first, then IK, then the pair tests (symmetry, hands vs hands, full-state checks at assembly,
pre-assembly, grasp and pre-grasp). Same IK seeds (dualasm._core.assembly_ik_seed) and
budget (7 attempts) as the C++ search, so the answers must be identical: the bench asserts
it for every scenario. It does not use the C++ search's reach / wrist tests (they only skip
IK that would fail) or its caches; the query counts printed for (iii) show how much of the
ratio comes from doing fewer queries and how much from doing them in C++.

--candidates N restricts every scenario, (iii) and the funnels to the first N rotations (index
order; default: all). --quick: 3 runs of the C++ search, 1 of the Python loop, the first 48
rotations and a 300-target scaling control, a smoke test of the script whose figures mean
little.
"""

from __future__ import annotations

import argparse
import collections
import resource
import statistics
import time

import numpy as np

import dualasm
from dualasm import _core
from dualasm.assembly import AssemblyTask, search_assembly

ARMS = ("right", "left")
PAPER = {"(i)": (1.1445936, 6.3096538), "(ii)": (150.17278133, 88.95728258)}
TARGET = {"(i)": (0.010, 0.200), "(ii)": (1.0, 1.0)}
QUICK = {"runs": 3, "loop_runs": 1, "candidates": 48, "scaling_targets": 300}


# ====================================================================== Python-loop baseline
class PythonLoop:
    """Method 1 / 2 / 3 as per-candidate Python loops over single queries (see the module
    docstring). ``queries`` counts the single calls by kind."""

    def __init__(self, task: AssemblyTask, seed: int = 0):
        self.t, self.seed = task, seed
        hand = task.hand
        self.hs = dualasm.Scene(None, hand)
        self.air = dualasm.Scene(task.robot, hand)
        self.tab = dualasm.Scene(task.robot, hand)
        T_table = {"A": task.T_world_A_table, "B": task.T_world_B_table}
        mesh = {"A": task.mesh_A, "B": task.mesh_B}
        tb = task.table
        for s in (self.hs, self.air, self.tab):
            s.set_table(tb.height, size=tb.size, center=tb.center, thickness=tb.thickness)
        for p in "AB":
            self.hs.add_object(p, mesh[p], T_table[p])
            self.hs.add_object(p + "0", mesh[p], np.eye(4))
            self.air.add_object(p, mesh[p], T_table[p])
            self.tab.add_object(p, mesh[p], T_table[p])
            self.tab.allow(p, "table")
        for a, b in task.allowed:
            self.air.allow(a, b)
            self.tab.allow(a, b)
        self.T_table = T_table
        self.grasps = {"A": task.grasps_A, "B": task.grasps_B}
        self.ik = {arm: task.robot.ik_solver(arm) for arm in ARMS}
        self.home = {"right": task.robot.initial_pose[:6], "left": task.robot.initial_pose[6:]}
        self.poses = task.candidate_poses()
        self.queries = collections.Counter()
        # Method 1, per candidate whose right arm passed: (candidate, right grasp, the failed
        # pair tests of its left candidates: Counter, or None when solved).
        self.method1_log: list[tuple[int, int, collections.Counter | None]] = []

    # ------------------------------------------------------------------ single queries
    def hand(self, T, w, against, T_obj=None) -> bool:
        """Whether the hand at T (world) collides with `against` (T_obj: the pose of a part
        whose copy at the origin is asked)."""
        self.queries["hand"] += 1
        if T_obj is not None:
            T = np.linalg.inv(T_obj) @ T
        return bool(self.hs.check_hand(w, T[None], against)[0])

    def hands(self, wr, Tr, wl, Tl) -> bool:
        self.queries["hands"] += 1
        return bool(self.hs.check_hand_pairs(wr, Tr[None], wl, Tl[None])[0])

    def valid(self, scene, q, held, w) -> bool:
        self.queries["state"] += 1
        return bool(scene.is_valid(q, held, jaw_width=w))

    def solve(self, arm, T, q0, part, g, cand, pose):
        self.queries["ik"] += 1
        seed = _core.assembly_ik_seed(self.seed, ARMS.index(arm), "AB".index(part), g, cand, pose)
        return self.ik[arm].solve(T, q_seed=q0, seed=seed, max_attempts=7)

    # ------------------------------------------------------------------ one candidate
    def setup(self, k):
        t = self.t
        T_A = self.poses[k]
        T_B = T_A @ t.T_A_B
        sh = np.eye(4)
        sh[:3, 3] = T_A[:3, :3] @ t.direction * t.retreat
        self.k = k
        self.asm, self.pre = {"A": T_A, "B": T_B}, {"A": T_A, "B": sh @ T_B}
        self.part = {"right": "A", "left": "B"}
        self.ev = {arm: {} for arm in ARMS}  # per grasp, this candidate only

    def side(self) -> bool:
        m = self.t.candidates.side_margin
        for arm in ARMS:
            p = self.part[arm]
            V = (self.t.mesh_A if p == "A" else self.t.mesh_B)[0]
            c = self.asm[p][:3, :3] @ (0.5 * (V.min(0) + V.max(0))) + self.asm[p][:3, 3]
            if not _core.side_ok(arm, c, m):
                return False
        return True

    def grasp(self, arm, g) -> dict:
        """The grasp's TCP poses in this candidate (computed on every call of a candidate)."""
        p = self.part[arm]
        T_pt, w, _ = (x[g] for x in self.grasps[p])
        Tg = self.T_table[p] @ T_pt
        Tp = Tg.copy()
        Tp[:3, 3] -= self.t.approach_distance * Tg[:3, 2]
        e = dict(Tg=Tg, Tp=Tp, Ta=self.asm[p] @ T_pt, Tpa=self.pre[p] @ T_pt, w=w, T_pt=T_pt)
        self.ev[arm][g] = e
        return e

    # The per-pose checks of one grasp.
    def table_hand(self, arm, e) -> bool:
        p = self.part[arm]
        o = "B" if p == "A" else "A"
        return not (
            self.hand(e["Tg"], e["w"], ["table", o])
            or self.hand(e["Tp"], self.t.open_width, ["table", "A", "B"])
        )

    def asm_hand(self, arm, e, key, poses) -> bool:
        o = "B" if self.part[arm] == "A" else "A"
        return not (
            self.hand(e[key], e["w"], ["table"]) or self.hand(e[key], e["w"], [o + "0"], poses[o])
        )

    def table_ik(self, arm, g, e) -> bool:
        p = self.part[arm]
        q_pre = self.solve(arm, e["Tp"], self.home[arm], p, g, -1, 0)
        q_g = None if q_pre is None else self.solve(arm, e["Tg"], q_pre, p, g, -1, 1)
        e["q_pre"], e["q_g"] = q_pre, q_g
        return q_g is not None

    def asm_ik(self, arm, g, e) -> bool:
        e["q_a"] = self.solve(arm, e["Ta"], self.home[arm], self.part[arm], g, self.k, 2)
        return e["q_a"] is not None

    def preasm_ik(self, arm, g, e) -> bool:
        if self.part[arm] == "A":  # A does not move between pre-assembly and assembly
            e["q_pa"] = e["q_a"]
        else:
            e["q_pa"] = self.solve(arm, e["Tpa"], e["q_a"], self.part[arm], g, self.k, 3)
        return e["q_pa"] is not None

    def hand_only(self, arm, g) -> bool:
        e = self.grasp(arm, g)
        ok = (
            self.table_hand(arm, e)
            and self.asm_hand(arm, e, "Ta", self.asm)
            and self.asm_hand(arm, e, "Tpa", self.pre)
        )
        e["hand_ok"] = ok
        return ok

    def ik_chain(self, arm, g) -> bool:
        """IK at all four poses of a grasp that passed hand_only, once per candidate."""
        e = self.ev[arm][g]
        if "ik_ok" not in e:
            e["ik_ok"] = (
                self.table_ik(arm, g, e) and self.asm_ik(arm, g, e) and self.preasm_ik(arm, g, e)
            )
        return e["ik_ok"]

    def method1_chain(self, arm, g) -> bool:
        """The paper's Method 1 for one grasp: pose by pose, hand check then IK."""
        e = self.grasp(arm, g)
        return (
            self.table_hand(arm, e)
            and self.table_ik(arm, g, e)
            and self.asm_hand(arm, e, "Ta", self.asm)
            and self.asm_ik(arm, g, e)
            and self.asm_hand(arm, e, "Tpa", self.pre)
            and self.preasm_ik(arm, g, e)
        )

    def pair(self, gr, gl):
        """The pair tests in the C++ order; returns the first failing test's name or None."""
        r, lf = self.ev["right"][gr], self.ev["left"][gl]
        if not _core.symmetry_ok(
            r["Ta"][:3, 3], lf["Ta"][:3, 3], self.t.candidates.symmetry_margin
        ):
            return "symmetry"
        for key, where in (("Ta", "assembly"), ("Tpa", "pre-assembly")):
            if self.hands(r["w"], r[key], lf["w"], lf[key]):
                return f"hands collide at {where}"
        held = {"right": ("A", np.linalg.inv(r["T_pt"])), "left": ("B", np.linalg.inv(lf["T_pt"]))}
        w = (r["w"], lf["w"])
        cat = {k: np.concatenate([r[k], lf[k]]) for k in ("q_pre", "q_g", "q_pa", "q_a")}
        if not (
            self.valid(self.air, cat["q_a"], held, w) and self.valid(self.air, cat["q_pa"], held, w)
        ):
            return "state_assembly"
        if not (
            self.valid(self.tab, cat["q_g"], held, w)
            and self.valid(self.air, cat["q_pre"], {}, self.t.open_width)
        ):
            return "state_table"
        return None

    # ------------------------------------------------------------------ the methods
    def run(self, method, candidates) -> list[tuple[int, int, int]]:
        nA, nB = len(self.grasps["A"][0]), len(self.grasps["B"][0])
        found = []
        for k in candidates:
            self.setup(k)
            if not self.side():
                continue
            if method == "method1":
                gr = next((g for g in range(nA) if self.method1_chain("right", g)), None)
                if gr is None:
                    continue
                why = collections.Counter()
                for gl in range(nB):
                    if not self.method1_chain("left", gl):
                        continue
                    fail = self.pair(gr, gl)
                    if fail is None:
                        self.method1_log.append((k, gr, None))
                        return [(k, gr, gl)]
                    why[fail] += 1
                self.method1_log.append((k, gr, why))
                continue
            LR = [g for g in range(nA) if self.hand_only("right", g)]
            LL = [g for g in range(nB) if self.hand_only("left", g)] if LR else []
            if method == "method2":
                for gr in LR:
                    if not self.ik_chain("right", gr):
                        continue
                    for gl in LL:
                        if self.ik_chain("left", gl) and self.pair(gr, gl) is None:
                            return [(k, gr, gl)]
                continue
            FR = [g for g in LR if self.ik_chain("right", g)]
            FL = [g for g in LL if self.ik_chain("left", g)] if FR else []
            found += [(k, gr, gl) for gr in FR for gl in FL if self.pair(gr, gl) is None]
        return sorted(found)


# ====================================================================== helpers
def cpu() -> float:
    r = resource.getrusage(resource.RUSAGE_SELF)
    return r.ru_utime + r.ru_stime


def timed(fn, runs):
    """(mean s, median s, mean CPU s of this process, last result) of `runs` calls."""
    ts, cs, out = [], [], None
    for _ in range(runs):
        c0, t0 = cpu(), time.perf_counter()
        out = fn()
        ts.append(time.perf_counter() - t0)
        cs.append(cpu() - c0)
    return statistics.mean(ts), statistics.median(ts), statistics.mean(cs), out


def ms(x) -> str:
    return f"{x * 1e3:8.1f}"


def triples(r):
    return sorted((s.candidate, s.grasp_id["right"], s.grasp_id["left"]) for s in r.solutions)


def machine_scaling(task, workers: int, n: int = 3000) -> str:
    """Control for the worker speed-up: an embarrassingly parallel IK batch (no shared
    mutable state) on 1 and on ``workers`` threads. On a VM whose vCPUs share physical
    cores this bounds what any search can gain from a second worker."""
    robot = task.robot
    lo, hi = robot.joint_limits("right")
    Q = np.random.default_rng(0).uniform(lo, hi, (n, 6))
    T = np.array([robot.fk("right", q) for q in Q])
    solver, q0 = robot.ik_solver("right"), robot.initial_pose[:6]
    times = {1: [], workers: []}
    for _ in range(5):
        for w in times:
            t0 = time.perf_counter()
            solver.solve_batch(T, q_seed=q0, workers=w)
            times[w].append(time.perf_counter() - t0)
    ratio = statistics.median(times[1]) / statistics.median(times[workers])
    return f"IK batch of {n} targets {ratio:.2f}x faster on {workers} workers than on 1"


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--runs", type=int, default=10, help="timed runs of the C++ search")
    ap.add_argument("--loop-runs", type=int, default=10, help="timed runs of the Python loop")
    ap.add_argument("--sample", default="peg_hole")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--candidates", type=int, default=0, help="first N rotations only (0: all)")
    ap.add_argument("--scaling-targets", type=int, default=3000, help="IK batch, scaling control")
    ap.add_argument("--quick", action="store_true", help=f"smoke test: {QUICK}")
    if ap.parse_known_args()[0].quick:
        ap.set_defaults(**QUICK)
    args = ap.parse_args()

    t0 = time.perf_counter()
    task = AssemblyTask.from_sample(args.sample)
    t_task = time.perf_counter() - t0
    t0 = time.perf_counter()
    task.engine()
    t_engine = time.perf_counter() - t0
    n_all = len(task.candidate_poses())
    n_cand = min(args.candidates, n_all) if args.candidates > 0 else n_all
    # None: the C++ search's own full list (what a user gets); else the first n_cand.
    subset = None if n_cand == n_all else list(range(n_cand))
    over = (
        f"all {n_all} rotations" if subset is None else f"the first {n_cand} of {n_all} rotations"
    )
    print(f"task: {task}")
    print(f"grasp planning + task {t_task:.2f} s; engine (IK seed tables, BVHs) {t_engine:.2f} s")
    with open("/proc/loadavg") as f:
        print(f"load average before the runs: {' '.join(f.read().split()[:3])} (2 cores)")

    # ------------------------------------------------------------ choose the scenarios
    solved = {m: [] for m in ("method1", "method2")}
    unsolved = {m: [] for m in ("method1", "method2")}
    for c in range(n_cand):
        for m in solved:
            r = search_assembly(task, m, candidates=[c])
            if r.ok:
                solved[m].append(c)
            elif r.stage("side").passed:
                unsolved[m].append(c)
    print(
        f"candidates on which the method alone succeeds: Method 1 {len(solved['method1'])}, "
        f"Method 2 {len(solved['method2'])} of {n_cand}"
    )
    if not solved["method2"]:
        raise SystemExit(
            f"Method 2 succeeds on none of {over}: nothing to time (raise --candidates)"
        )
    scen, notes = {}, {}
    for m in solved:
        known = solved[m][0] if solved[m] else None
        if known is None:  # the method succeeds nowhere: time it on Method 2's candidate
            known, notes[m] = solved["method2"][0], "no Method-1 solution exists"
        scen[("(i)", m)] = [known]
        scen[("(ii)", m)] = [c for c in unsolved[m] if c != known][:9] + [known]
    for (name, m), cands in scen.items():
        print(f"{name:<5} {m}: candidates {cands}" + (f"  ({notes[m]})" if m in notes else ""))

    # ------------------------------------------------------------ (i), (ii)
    loop = PythonLoop(task)
    print(
        f"\n{'scen.':<5} {'method':<8} {'C++ mean / median ms':>21} {'status':>10} "
        f"{'Python loop mean / median ms':>29} {'ratio':>6} {'target':>8} {'paper':>9}"
    )
    results = {}
    for (name, m), cands in scen.items():
        mean, med, _, r = timed(
            lambda m=m, c=cands: search_assembly(task, m, candidates=c), args.runs
        )
        pm, pmd, _, pr = timed(lambda m=m, c=cands: loop.run(m, c), args.loop_runs)
        assert pr == triples(r), (name, m, pr, triples(r))
        results[(name, m)] = r
        tgt = TARGET[name][0 if m == "method1" else 1]
        ok = "ok" if mean <= tgt else "MISSED"
        paper = PAPER[name][0 if m == "method1" else 1]
        print(
            f"{name:<5} {m:<8} {ms(mean)} / {ms(med)} {str(r.status):>10} "
            f"{ms(pm)} / {ms(pmd)}      {pm / mean:5.1f}x {tgt * 1e3:5.0f} ms {ok:<6} "
            f"{paper:7.2f} s" + ("  *" if m in notes else "")
        )
    if notes:
        print(f"  * no Method-1 solution exists on {over}: timed on Method 2's candidate")
    print("  answers of the Python loop == the C++ search: asserted for every row")

    # ------------------------------------------------------------ (iii)
    # 1 and N workers alternate run by run, so that load from outside hits both alike.
    samples = {w: ([], [], None) for w in (1, args.workers)}
    for _ in range(args.runs):
        for w in samples:
            c0, t0 = cpu(), time.perf_counter()
            r = search_assembly(task, "exhaustive", workers=w, candidates=subset)
            samples[w][0].append(time.perf_counter() - t0)
            samples[w][1].append(cpu() - c0)
            samples[w] = (samples[w][0], samples[w][1], r)
    per_w = {
        w: (statistics.mean(t), statistics.median(t), statistics.mean(c), r)
        for w, (t, c, r) in samples.items()
    }
    r1, rw = per_w[1][3], per_w[args.workers][3]
    assert triples(r1) == triples(rw)
    loop.queries.clear()
    pm, pmd, _, pr = timed(lambda: loop.run("exhaustive", range(n_cand)), args.loop_runs)
    loop_q = {k: v // args.loop_runs for k, v in loop.queries.items()}
    assert pr == triples(r1)
    print(
        f"\n(iii) Method 3 (exhaustive), {over}, {len(r1.solutions)} triples "
        f"(target <= 2000 ms, >= 1.8x on 2 workers, >= 50x the Python loop):"
    )
    for w, (mean, med, c, _) in per_w.items():
        print(
            f"  {w} worker{'s' if w > 1 else ' '}  {ms(mean)} / {ms(med)} ms (mean / median), "
            f"CPU {ms(c)} ms; Python loop / this: {pm / mean:5.1f}x (mean), "
            f"{pmd / med:5.1f}x (median)"
        )
    print(
        f"  speed-up 1 -> {args.workers} workers: {per_w[1][0] / per_w[args.workers][0]:.2f}x "
        f"(mean), {per_w[1][1] / per_w[args.workers][1]:.2f}x (median)"
    )
    scaling = machine_scaling(task, args.workers, args.scaling_targets)
    print(f"  the machine's own scaling, same run: {scaling}")
    print(f"  Python loop {ms(pm)} / {ms(pmd)} ms (mean / median); answers equal: True")
    print(
        f"  single queries per run: Python loop {dict(loop_q)}; C++ search IK solves "
        f"{r1.ik_calls} (hand, pair and state checks not counted; the hand checks vs the "
        f"other part and the hands vs hands are asked once per grasp / grasp pair)"
    )
    print(f"  C++ thread seconds ({args.workers} workers): {rw.timings}")

    # ------------------------------------------------------------ funnels
    print(f"\ncandidates per stage, Method 3 over {over}:")
    print(rw.funnel_table())
    for m in ("method1", "method2"):
        r = results[("(ii)", m)]
        print(f"\ncandidates per stage, {m}, scenario (ii):")
        print(r.funnel_table())

    # ------------------------------------------------------------ diversity
    print("\ndistinct (right, left) grasp pairs per orientation (the paper's diversity argument):")
    per = [n for _, _, n in rw.pairs_per_candidate if n > 0]
    print(
        f"  Method 3: {len(per)} orientations with solutions; pairs per orientation "
        f"min {min(per) if per else 0} / mean {np.mean(per) if per else 0:.2f} / max "
        f"{max(per) if per else 0}; {len(rw.solutions)} triples using "
        f"{len({s.grasp_id['right'] for s in rw.solutions})} distinct right and "
        f"{len({s.grasp_id['left'] for s in rw.solutions})} distinct left grasps"
    )
    for m in ("method1", "method2"):
        r = search_assembly(task, m, candidates=subset)
        print(
            f"  {m}: {len(solved[m])} orientations solvable on their own, 1 pair each by "
            f"design; over {over} it stops at candidate "
            f"{r.solution.candidate if r.ok else '-'} ({r.status}, "
            f"{r.candidates_examined} examined)"
        )
    # Method 2's choice per orientation: how many right / left grasps pass the hand checks.
    lists = [
        (r.stage("preassembly_hand", "right").passed, r.stage("preassembly_hand", "left").passed)
        for c in solved["method2"]
        for r in [search_assembly(task, "method2", candidates=[c])]
    ]
    if lists:
        mr, ml = np.mean([a for a, _ in lists]), np.mean([b for _, b in lists])
        print(
            f"  Method 2's lists on its solved orientations: right {mr:.1f}, left {ml:.1f} "
            f"grasps after the hand checks (mean); Method 1 keeps 1 right grasp per orientation"
        )

    # ------------------------------------------------------------ why Method 1 fails
    loop.method1_log.clear()
    loop.run("method1", range(n_cand))
    chosen = collections.Counter(gr for _, gr, _ in loop.method1_log)
    m3_right = sorted({s.grasp_id["right"] for s in rw.solutions})
    with_sol = sorted({s.candidate for s in rw.solutions})
    print(
        f"\nMethod 1's right choice per orientation (right arm done, over {over}): "
        f"{dict(chosen.most_common())}; Method 3's solutions use right grasps {m3_right}"
    )
    if not solved["method1"]:
        at_sol = [(k, gr, why) for k, gr, why in loop.method1_log if k in with_sol]
        fails = sum((why for _, _, why in at_sol if why), collections.Counter())
        print(
            f"  on the {len(with_sol)} orientations with a Method-3 solution Method 1 commits "
            f"to right grasp(s) {sorted({gr for _, gr, _ in at_sol})} (listed first: higher "
            f"score); every left grasp that passes its own chain then fails a pair test "
            f"against it: {dict(fails)}"
        )
        P, W, S = task.grasps_A
        for g in sorted({gr for _, gr, _ in at_sol} | set(m3_right)):
            print(
                f"  right grasp {g}: score {S[g]:.3f}, TCP in A {np.round(P[g][:3, 3], 3)} m, "
                f"approach {np.round(P[g][:3, 2], 2)}, jaw {W[g] * 1e3:.0f} mm"
            )


if __name__ == "__main__":
    main()
