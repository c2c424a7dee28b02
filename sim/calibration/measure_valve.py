#!/usr/bin/env python3
"""`python3 sim/calibration/measure_valve.py` (NumPy): the numbers of EXPERIMENTS.md,
"The recordings against the teacher". Label-free phase statistics of the valve demonstrations, real (Baxter) vs simulated teacher.

Method (identical for both data sets; reimplementable as is):
  * rows are resampled (200 rows, nominal dt = 0.1 s); all times/speeds are NOMINAL (per 0.1 s row).
  * speed v_i = |central difference of position| / dt (one-sided at the ends), then a centred
    3-tap moving average [1,1,1]/3 with edge replication.
  * pause = maximal run of rows with v < VTHR (0.015 m/s) lasting >= MINPAUSE rows (3 rows = 0.3 s).
    (10 % of the demo's peak speed fails on the real data: the real turns of demos 4,7,8 are
    slower than 10 % of the retreat's peak, so the turn would vanish into the holds.)
  * phases: REST0 = pause touching row 0; REST1 = pause touching the last row;
    GRASP = first other pause with min |p - valve_start.p| < 3 cm; HOLD = last other pause with
    min |p - valve_goal.p| < 3 cm; GO = between REST0 and GRASP (reach + approach),
    TURN = between GRASP and HOLD, RETREAT = between HOLD and REST1 (release + return).
    Durations = rows x dt (the 7 phases partition the 200 rows -> sum 20 s).
  * spatial spread: each phase's rows [s, e] mapped to u in [0,1], linearly resampled to 50 points
    (quaternions: sign-continuous, componentwise lerp + normalise); per frame F:
    p_loc = R_F^T (p - p_F), q_loc = q_F^-1 * q. Position RMS = sqrt(mean over demos and u of
    |p_loc - mean_demos(p_loc)|^2) (mm). Orientation: mean = normalised sum of q_loc after
    sign alignment to demo 1 (then re-aligned to that mean, 2 passes); deviation angle =
    2 acos(|<q_mean, q_loc>|); RMS over demos and u (deg).
  * speed profile (GO/TURN/RETREAT): peak = max v in phase, mean = path length / duration over rows
    s-1..e+1, ratio peak/mean (untrimmed min jerk: 1.875; MJref = the same code on an ideal min-jerk move
    of the same peak, whose tails below VTHR are cut the same way), t_peak = (argmax - s)/(e - s), r_mj = correlation of v
    (50 pts) with 30u^2(1-u)^2, n_sub = number of local maxima of v with prominence >= 20 % of the
    phase peak (prominence as in scipy.signal.find_peaks), straight = path length / chord.
  * jitter: RMS of |p[i+1] - 2 p[i] + p[i-1]| (mm, raw positions, no smoothing) over all rows and
    over GRASP+HOLD rows; noise = residual from a 5-point quadratic Savitzky-Golay smoother
    SG5 = [-3,12,17,12,-3]/35 (RMS |x - SG5(x)| in mm; for orientation the angle between q and the
    normalised SG5-smoothed q, deg), over all rows and within GRASP / HOLD ("tremor").
"""
import os
import numpy as np

DT, VTHR, MINPAUSE, NEAR, NU = 0.1, float(os.environ.get("VTHR", 0.015)), 3, 0.03, 50
PH = ["REST0", "GO", "GRASP", "TURN", "HOLD", "RETREAT", "REST1"]
ROOT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..")
SETS = [("real", os.path.join(ROOT, "data", "baxter_valve")), ("sim", os.environ.get("SIM", os.path.join(ROOT, "data", "valve_sim")))]


def load(path):
    head = open(path).readline().strip().split(",")
    d = np.loadtxt(path, delimiter=",", skiprows=1)
    c = {k: d[:, i] for i, k in enumerate(head)}
    g = lambda *ks: np.stack([c[k] for k in ks], 1)
    fr = {}
    for f in ("valve_start", "valve_goal"):
        fr[f] = (g(*[f"{f}.p.{a}" for a in "xyz"])[0], g(*[f"{f}.q.{a}" for a in "wxyz"])[0])
    return dict(t=c["t"], p=g("x", "y", "z"), q=g("qw", "qx", "qy", "qz"), fr=fr)


def qmul(a, b):
    w1, x1, y1, z1 = np.moveaxis(a, -1, 0); w2, x2, y2, z2 = np.moveaxis(b, -1, 0)
    return np.stack([w1*w2-x1*x2-y1*y2-z1*z2, w1*x2+x1*w2+y1*z2-z1*y2,
                     w1*y2-x1*z2+y1*w2+z1*x2, w1*z2+x1*y2-y1*x2+z1*w2], -1)


def qconj(q): return q * np.array([1, -1, -1, -1])


def rot(q):
    w, x, y, z = q / np.linalg.norm(q)
    return np.array([[1-2*(y*y+z*z), 2*(x*y-w*z), 2*(x*z+w*y)], [2*(x*y+w*z), 1-2*(x*x+z*z), 2*(y*z-w*x)],
                     [2*(x*z-w*y), 2*(y*z+w*x), 1-2*(x*x+y*y)]])


def continuous(q):
    q = q.copy()
    for i in range(1, len(q)):
        if np.dot(q[i], q[i-1]) < 0: q[i] = -q[i]
    return q


def speed(p):
    v = np.linalg.norm(np.gradient(p, DT, axis=0), axis=1)
    return np.convolve(np.pad(v, 1, mode="edge"), np.ones(3) / 3, "valid")


def runs(mask):
    out, i = [], 0
    while i < len(mask):
        if mask[i]:
            j = i
            while j + 1 < len(mask) and mask[j+1]: j += 1
            if j - i + 1 >= MINPAUSE: out.append((i, j))
            i = j + 1
        else: i += 1
    return out


def segment(D):
    p, n = D["p"], len(D["p"])
    v = speed(p); pauses = runs(v < VTHR)
    ds = np.linalg.norm(p - D["fr"]["valve_start"][0], axis=1)
    dg = np.linalg.norm(p - D["fr"]["valve_goal"][0], axis=1)
    r0 = next((r for r in pauses if r[0] == 0), (0, -1))
    r1 = next((r for r in pauses if r[1] == n-1), (n, n-1))
    mid = [r for r in pauses if r not in (r0, r1)]
    gr = next(r for r in mid if ds[r[0]:r[1]+1].min() < NEAR)
    ho = [r for r in mid if dg[r[0]:r[1]+1].min() < NEAR][-1]
    assert ho != gr and ho[0] > gr[1], "turn not separated"
    b = [(r0[0], r0[1]), (r0[1]+1, gr[0]-1), gr, (gr[1]+1, ho[0]-1), ho, (ho[1]+1, r1[0]-1), (r1[0], r1[1])]
    inner = {ph: [r for r in mid if r not in (gr, ho) and b[k][0] <= r[0] and r[1] <= b[k][1]]
             for k, ph in ((1, "GO"), (3, "TURN"), (5, "RETREAT"))}
    return v, b, inner, pauses


def resample_phase(x, s, e, quat=False):
    u = np.linspace(0, 1, NU); idx = s + u * max(e - s, 0)
    i0 = np.clip(np.floor(idx).astype(int), s, e); i1 = np.minimum(i0 + 1, e); w = (idx - i0)[:, None]
    y = x[i0] * (1 - w) + x[i1] * w
    return y / np.linalg.norm(y, axis=1, keepdims=True) if quat else y


def qmean(Q):  # Q: demos x NU x 4
    ref = Q[0]
    for _ in range(2):
        A = Q * np.sign(np.sum(Q * ref, -1, keepdims=True) + 1e-300)
        ref = A.sum(0); ref /= np.linalg.norm(ref, axis=-1, keepdims=True)
    return ref


def ang(a, b): return np.degrees(2 * np.arccos(np.clip(np.abs(np.sum(a * b, -1)), 0, 1)))


def prominent_peaks(v, frac):
    pk = [i for i in range(1, len(v)-1) if v[i] > v[i-1] and v[i] >= v[i+1]]
    n, top = 0, v.max()
    for i in pk:
        L = i
        while L > 0 and v[L-1] <= v[i]: L -= 1
        R = i
        while R < len(v)-1 and v[R+1] <= v[i]: R += 1
        if v[i] - max(v[L:i+1].min(), v[i:R+1].min()) >= frac * top: n += 1
    return n


SG5 = np.array([-3, 12, 17, 12, -3]) / 35.0  # 5-point quadratic Savitzky-Golay smoother


def ma5(x):  # SG5 smoothing per column, edge replication (residual x - ma5(x) ~ noise, exact 0 on quadratics)
    return np.stack([np.convolve(np.pad(x[:, j], 2, mode="edge"), SG5, "valid") for j in range(x.shape[1])], 1)


def mj_ref(peak, dur):  # same peak/mean procedure on an ideal min-jerk move of this peak speed & duration
    t = np.arange(-10, int(round(dur / DT)) + 11) * DT; u = np.clip(t / dur, 0, 1)
    L = peak * dur / 1.875; p = np.zeros((len(t), 3)); p[:, 0] = L * u**3 * (10 - 15*u + 6*u*u)
    v = speed(p); m = np.where(v >= VTHR)[0]; s, e = m[0], m[-1]
    Lp = np.linalg.norm(np.diff(p[s-1:e+2], axis=0), axis=1).sum(); return v.max() / (Lp / ((e - s + 2) * DT))


def ms(a): a = np.asarray(a, float); return f"{a.mean():7.2f} {a.std():6.2f}"


def analyse(folder):
    demos = [load(f"{folder}/demo_{i}.csv") for i in range(1, 9)]
    R = dict(total=[], dur={k: [] for k in PH}, inner={}, sp={}, spd={}, jit=[], jit_hold=[],
             trem_p=[], trem_q=[], start=[], end=[], sh=[], pauses=[])
    loc = {(f, k): ([], []) for f in ("valve_start", "valve_goal") for k in PH}
    for D in demos:
        D["q"] = continuous(D["q"]); p, q = D["p"], D["q"]
        R["total"].append(len(p) * DT); R["start"].append(p[0]); R["end"].append(p[-1])
        v, b, inner, pauses = segment(D)
        R["pauses"].append([(r[1]-r[0]+1)*DT for r in pauses])
        for k, (s, e) in zip(PH, b): R["dur"][k].append((e - s + 1) * DT)
        for k, lst in inner.items(): R["inner"].setdefault(k, []).append([(r[1]-r[0]+1)*DT for r in lst])
        for f, (pf, qf) in D["fr"].items():
            pl = (p - pf) @ rot(qf); ql = continuous(qmul(qconj(qf)[None], q))
            for k, (s, e) in zip(PH, b):
                loc[(f, k)][0].append(resample_phase(pl, s, e)); loc[(f, k)][1].append(resample_phase(ql, s, e, True))
        for k in ("GO", "TURN", "RETREAT"):
            s, e = b[PH.index(k)]; seg = v[s:e+1]; a0, a1 = max(s-1, 0), min(e+1, len(p)-1)
            L = np.linalg.norm(np.diff(p[a0:a1+1], axis=0), axis=1).sum()
            T = (a1 - a0) * DT; u = np.linspace(0, 1, NU)
            vr = np.interp(u * (len(seg)-1), np.arange(len(seg)), seg)
            R["spd"].setdefault(k, []).append([seg.max(), L / T, seg.max() / (L / T), (seg.argmax()) / max(len(seg)-1, 1),
                                               np.corrcoef(vr, 30*u**2*(1-u)**2)[0, 1], prominent_peaks(seg, 0.2),
                                               L / np.linalg.norm(p[a1] - p[a0]), mj_ref(seg.max(), T * 1.2)])
        d2 = np.linalg.norm(p[2:] - 2*p[1:-1] + p[:-2], axis=1) * 1000
        R["jit"].append(np.sqrt(np.mean(d2**2))); R.setdefault("hp", []).append(np.sqrt(np.mean(np.sum((p - ma5(p))[2:-2]**2, 1))) * 1000)
        hold_rows = np.r_[b[2][0]:b[2][1]+1, b[4][0]:b[4][1]+1]
        hr = hold_rows[(hold_rows > 0) & (hold_rows < len(p)-1)] - 1
        R["jit_hold"].append(np.sqrt(np.mean(d2[hr]**2)))
        tp, tq = [], []
        for s, e in (b[2], b[4]):
            hp = p[s:e+1] - ma5(p)[s:e+1]; tp.append(np.sqrt(np.mean(np.sum(hp**2, 1))) * 1000)
            qs = ma5(q)[s:e+1]; qs /= np.linalg.norm(qs, axis=1, keepdims=True); tq.append(np.sqrt(np.mean(ang(q[s:e+1], qs)**2)))
        R["trem_p"].append(tp); R["trem_q"].append(tq)
    R["turn"] = [ang(D["fr"]["valve_start"][1], D["fr"]["valve_goal"][1]) for D in demos]
    for (f, k), (P, Q) in loc.items():
        P, Q = np.array(P), np.array(Q)
        dp = np.sqrt(np.mean(np.sum((P - P.mean(0))**2, -1))) * 1000
        dq = np.sqrt(np.mean(ang(Q, qmean(Q)[None])**2))
        bias = np.linalg.norm(P.mean((0, 1))) * 1000
        R["sp"][(f, k)] = (dp, dq, bias)
        R.setdefault("prof", {})[(f, k)] = (np.sqrt(np.mean(np.sum((P - P.mean(0))**2, -1), 0)) * 1000,
                                           np.sqrt(np.mean(ang(Q, qmean(Q)[None])**2, 0)))
    return R


def main():
    res = {name: analyse(folder) for name, folder in SETS}
    out = []; w = out.append
    w(f"VTHR={VTHR} m/s (nominal), MINPAUSE={MINPAUSE} rows={MINPAUSE*DT:.1f} s, NEAR={NEAR} m, smoothing 3-tap MA")
    for n, R in res.items():
        T = np.array(R["total"]); w(f"[{n}] total duration: rows*dt = {T.mean():.1f} s (std {T.std():.2f}) -- fixed by resampling")
    w("\n1-2. PHASE DURATIONS (nominal s; mean std CV) per demo listed")
    w(f"{'phase':8s} | {'real mean  std   CV':22s} | {'sim mean  std   CV':22s} | real per demo / sim per demo")
    for k in PH:
        row = f"{k:8s}"
        for n in res:
            d = np.array(res[n]["dur"][k]); row += f" | {d.mean():6.2f} {d.std():5.2f} {d.std()/d.mean() if d.mean() else 0:5.2f}    "
        row += " | " + " ".join(f"{x:.1f}" for x in res["real"]["dur"][k]) + " / " + " ".join(f"{x:.1f}" for x in res["sim"]["dur"][k])
        w(row)
    for n, R in res.items():
        c = [len(x) for x in R["pauses"]]
        w(f"[{n}] pauses per demo (all, >= 0.3 s): {c}; durations: " + "; ".join(" ".join(f"{d:.1f}" for d in x) for x in R["pauses"]))
        for k, lst in R["inner"].items():
            w(f"[{n}]   extra pauses inside {k:7s}: count {[len(x) for x in lst]}, durations {[round(d,1) for x in lst for d in x]}")
    w("\n3. SPATIAL SPREAD across demos after phase time-normalisation: pos RMS (mm) / orient RMS (deg) / |mean local pos| (mm)")
    w(f"{'phase':8s} | {'frame valve_start real':24s} | {'sim':20s} || {'frame valve_goal real':24s} | sim")
    for k in PH:
        row = f"{k:8s}"
        for f in ("valve_start", "valve_goal"):
            for n in res:
                dp, dq, bias = res[n]["sp"][(f, k)]; row += f" | {dp:6.1f} {dq:5.1f} {bias:6.0f}   "
            row += " |"
        w(row)
    us = [0, 12, 25, 37, 49]
    w("spread along the phase at u = 0, .25, .5, .75, 1 (pos mm / orient deg):")
    for f, k in (("valve_start", "GO"), ("valve_start", "TURN"), ("valve_goal", "TURN"), ("valve_goal", "RETREAT")):
        w(f"  {k:7s} in {f:11s} " + " || ".join(n + " " + " ".join(f"{res[n]['prof'][(f, k)][0][i]:.0f}/{res[n]['prof'][(f, k)][1][i]:.0f}" for i in us) for n in res))
    w("TURN duration vs turn angle (angle between the two frames' quaternions): linear fit dur = a + b*angle")
    for n, R in res.items():
        x = np.radians(R["turn"]); y = np.array(R["dur"]["TURN"]); b, a = np.polyfit(x, y, 1); r = y - (a + b*x)
        w(f"  [{n}] angles {np.round(R['turn'],1).tolist()} deg; a = {a:.2f} s, b = {b:.2f} s/rad (= {b*np.pi:.2f} s per pi), resid std {r.std():.2f} s (CV {r.std()/y.mean():.2f})")
    w("\n4. SPEED PROFILE (mean std over demos): peak m/s, mean m/s, peak/mean (MJref = ideal MJ through same trimming), t_peak (MJ .5), r_minjerk, n_sub, path/chord")
    names = ["peak", "mean", "pk/mean", "t_peak", "r_mj", "n_sub", "path/chord", "MJref pk/mean"]
    for k in ("GO", "TURN", "RETREAT"):
        for n in res:
            A = np.array(res[n]["spd"][k])
            w(f"{k:8s} {n:4s} " + "  ".join(f"{nm} {A[:, j].mean():.3f}±{A[:, j].std():.3f}" for j, nm in enumerate(names)))
    w("\n5. NOISE")
    for n, R in res.items():
        tp, tq = np.array(R["trem_p"]), np.array(R["trem_q"]); S, E = np.array(R["start"]), np.array(R["end"])
        w(f"[{n}] RMS 2nd diff all rows {ms(R['jit'])} mm | in GRASP+HOLD {ms(R['jit_hold'])} mm | hp-residual (x - SG5(x), rows 2..n-3) all rows {ms(R['hp'])} mm")
        w(f"[{n}] hold tremor (RMS of x - SG5(x)) pos GRASP {ms(tp[:,0])} HOLD {ms(tp[:,1])} mm; orient GRASP {ms(tq[:,0])} HOLD {ms(tq[:,1])} deg")
        w(f"[{n}] start pos spread {np.sqrt(np.mean(np.sum((S-S.mean(0))**2,1)))*1000:.1f} mm, end pos spread "
          f"{np.sqrt(np.mean(np.sum((E-E.mean(0))**2,1)))*1000:.1f} mm, |end-start| {np.linalg.norm(E-S,axis=1).mean()*1000:.0f} mm")
    for f in ("raw_demo_1_part1", "raw_demo_1_part2", "raw_demo_4_part1"):
        r = np.loadtxt(os.path.join(ROOT, "data", "baxter_valve", "raw", f"{f}.csv"), delimiter=",", skiprows=1)[:, 8:11]
        d2 = np.linalg.norm(r[2:] - 2*r[1:-1] + r[:-2], axis=1) * 1000
        w(f"[raw {f}] (static frame observation, real 10 Hz) RMS 2nd diff {np.sqrt(np.mean(d2**2)):.2f} mm, hp-residual {np.sqrt(np.mean(np.sum((r-ma5(r))**2,1)))*1000:.2f} mm")
    text = "\n".join(out); print(text)


if __name__ == "__main__":
    main()
