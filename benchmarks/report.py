"""The markdown table of a benchmark run (``benchmarks/results.md``)."""


def _f(x, fmt="{:.3g}"):
    if x is None:
        return "n/a"
    if isinstance(x, bool):
        return "yes" if x else "no"
    if isinstance(x, (int, float)):
        return fmt.format(x)
    return str(x)


def _rows(name, r):
    """(case, figure, value, baseline, ratio/agreement, target met) rows of one case."""
    if r.get("status") == "failed":
        return [(name, "failed", r.get("error", ""), "", "", "no")]
    if r.get("status") == "not available":
        return [(name, "not available", r["reason"], "", r["target"], "n/a")]
    mem = (name, "peak RSS (MB)", _f(r.get("peak_rss_mb")), "baseline process",
           _f(r.get("peak_rss_over_baseline")) + " x baseline", "")
    if name == "baseline":
        return [mem]
    if name == "time_domain":
        run, prof = r["run"], r["profile"]
        lad = ", ".join(f"{x['accuracy']:g}: {100 * x['order1_error']:.2g} %"
                        for x in r["ladder"])
        return [
            (name, "order-1 error by accuracy", lad,
             f"ref. accuracy {r['reference']['accuracy']:g}", f"chosen {r['chosen_accuracy']:g}",
             ""),
            (name, f"CPU / wall for {run['duration_s']:g} s simulated (s)",
             f"{_f(run['cpu_s'])} / {_f(run['wall_s'])}", "real time",
             f"real-time factor {_f(run['real_time_factor_cpu'])} (CPU), "
             f"{_f(run['real_time_factor'])} (wall)", _f(r["target_met"])),
            (name, "steps / derivative evaluations", f"{run['steps']} / "
             f"{run['derivative_evaluations']}", "",
             f"{_f(run['evaluations_per_step'])} evals/step", ""),
            (name, "one derivative evaluation (ms)", _f(1e3 * prof["derivative_evaluation_s"]),
             "", f"{_f(100 * prof['evaluation_share_of_cpu'])} % of CPU", ""),
            *[(name, f"{f['model']}, {f['leaf']} leaves: CPU for {f['duration_s']:g} s "
               "simulated (s); one evaluation (ms)",
               f"{_f(f['cpu_s'])}; {_f(1e3 * f['derivative_evaluation_s'])}",
               "python form" if f["leaf"] == "compiled" else "",
               f"real-time factor {_f(f['real_time_factor_cpu'])} (CPU)", "")
              for f in r.get("forms", {}).values()],
            *[(name, f"{m}: compiled vs python, order-1 SW accel / tie rod (rel.)",
               f"{a['sw_accel_order1_dps2']:.1e} / {a['tie_rod_force_order1_N']:.1e}", "",
               f"speed-up {_f(a['speedup_cpu'])}x CPU", "")
              for m, a in r.get("agreement_compiled_vs_python", {}).items()],
            *[(name, f"{a['scheme']} at {a['accuracy']:g}: CPU (s), order-1 error",
               f"{_f(a['cpu_s'])}, {100 * a['order1_error']:.2g} %",
               f"radau3 at {a['accuracy']:g}: "
               f"{_f(next(x['cpu_s'] for x in r['ladder'] if x['accuracy'] == a['accuracy']))}",
               f"{r['ladder_duration_s']:g} s run", "") for a in r.get("scheme_alternatives", [])],
            mem]
    if name == "coupling":
        rows = []
        for k, x in r["runs"].items():
            rows.append((name, f"{k}: order-1 / history error, CPU / wall (s)",
                         f"{100 * x['order1_error']:.2g} % / {100 * x['history_rms_error']:.2g}"
                         f" %, {_f(x['cpu_s'])} / {_f(x['wall_s'])}", "tight monolithic", "",
                         ""))
        rows.append((name, "error ratio cosim/monolithic", _f(
            r["error_ratio_cosim_over_monolithic"]), "cosim 250 Hz",
            f"CPU ratio mono/cosim {_f(r['cpu_ratio_monolithic_over_cosim'])} (wall "
            f"{_f(r['wall_ratio_monolithic_over_cosim'])})", _f(r["target_met"])))
        return rows + [mem]
    if name == "peer":
        rows = []
        for k, x in r["runs"].items():
            rows.append((name, f"tol {k}: CPU rig / scipy (s)",
                         f"{_f(x['rig_cpu_s'])} / {_f(x['scipy_cpu_s'])}", "scipy Radau",
                         f"CPU ratio {_f(x['cpu_ratio_rig_over_scipy'])} (wall "
                         f"{_f(x['wall_ratio_rig_over_scipy'])}); error rig "
                         f"{x['rig_error']:.1e}, scipy {x['scipy_error']:.1e}",
                         _f(x["cpu_ratio_rig_over_scipy"] <= 1.0) if k == "1e-06" else ""))
        me = r.get("matched_error")
        if me:
            rows.append((name, "at matched error: CPU ratio rig / scipy",
                         _f(me["cpu_ratio_rig_over_scipy"]), "scipy Radau at 1e-6",
                         f"rig at {me['rig_tolerance']:g} (error {me['rig_error']:.1e} <= "
                         f"{me['scipy_error']:.1e})", ""))
        return rows + [mem]
    if name == "sweep":
        per, lin = r["periodic"], r["linear"]
        rows = [(name, f"{r['what']}: periodic sweep wall / CPU (s)",
                 f"{_f(per['wall_s'])} / {_f(per['cpu_s'])}", "time domain per case",
                 f"speed-up per case (CPU) {_f(r['speed_up_periodic_over_time_cpu'])}", ""),
                (name, "periodic sweep again, warm caches (s)", _f(per.get("warm_wall_s")),
                 "", "", ""),
                (name, f"study path: one shared linearisation, {len(per['sw_accel_order1_dps2'])}"
                       " harmonic-balance solves (s)",
                 _f(per.get("shared_linearisation_wall_s")), "per-speed linearisations",
                 f"shared: {_f(per.get('shared_linearisation'))}; max diff "
                 f"{_f(per.get('shared_max_rel_diff'), '{:.1e}')}", ""),
                (name, "linear (friction stuck) sweep wall (s)", _f(lin["wall_s"]), "", "",
                 "")]
        for c in r["time_domain_checks"]:
            rows.append((name, f"{c['speed_mph']:g} mph: time / periodic (deg/s^2)",
                         f"{_f(c['time_sw_accel_order1_dps2'], '{:.1f}')} / "
                         f"{_f(c['periodic_sw_accel_order1_dps2'], '{:.1f}')}",
                         "time domain (radau3)", f"{100 * c['rel_diff']:+.2f} %", ""))
        rows.append((name, "critical speed periodic / linear (mph)",
                     f"{_f(per['critical_speed_mph'])} / {_f(lin['critical_speed_mph'])}", "",
                     f"worst periodic-vs-time {100 * r['max_rel_diff_periodic_vs_time']:.2f} %",
                     _f(r["target_met"])))
        return rows + [mem]
    if name == "diagnosis":
        return [(name, r["what"], f"{_f(r['wall_s'])} s wall, {_f(r['cpu_s'])} s CPU",
                 "2 minutes", f"effects {', '.join(r['effects'])}; shrink "
                 f"{_f(r['shrink_fraction'])}", _f(r["target_met"])), mem]
    if name == "diagnosis_time":
        return [(name, r["what"], f"{_f(r['wall_s'])} s wall", "",
                 f"accuracy {_f(r['accuracy'])}, false alarms {_f(r['false_alarm_rate'])}, "
                 f"median shrink {_f(r['median_shrink_fraction'])}", _f(r["target_met"])),
                mem]
    return [mem]


def markdown(doc):
    """Markdown text: the command, the machine, one table of every case's figures."""
    lines = [f"# Benchmark results ({'quick' if doc['quick'] else 'full'})", "",
             f"Command: `{doc['command']}` on {doc['machine']['platform']}, "
             f"{doc['machine']['cpus']} CPUs, Python {doc['machine']['python']}; load average "
             f"at the start {doc['machine'].get('load_average', 'n/a')} (a shared machine "
             "inflates wall times; ratios use CPU time of the benchmark process).", "",
             "| case | figure | value | baseline | ratio / agreement | target met |",
             "|---|---|---|---|---|---|"]
    for name, r in doc["cases"].items():
        for row in _rows(name, r):
            lines.append("| " + " | ".join(str(c) for c in row) + " |")
    lines += ["", "## Targets", ""]
    for name, r in doc["cases"].items():
        if r.get("target"):
            lines.append(f"- **{name}**: {r['target']}")
    missed = gaps(doc)
    if missed:
        lines += ["", "## Gaps: cause and what would close them", ""] + missed
    return "\n".join(lines) + "\n"


def gaps(doc):
    """Markdown bullets: each missed target with its measured cause and what would close it."""
    out = []
    c = doc["cases"]
    td = c.get("time_domain", {})
    if "run" in td and not td["target_met"]:
        run, prof = td["run"], td["profile"]
        rtf = run["real_time_factor_cpu"]
        alt_txt = ""
        for a in td.get("scheme_alternatives") or []:
            rad = next(x["cpu_s"] for x in td["ladder"] if x["accuracy"] == a["accuracy"])
            alt_txt += (f" An explicit scheme is no way out: {a['scheme']} at the same "
                        f"accuracy took {_f(a['cpu_s'])} s CPU for the "
                        f"{td['ladder_duration_s']:g} s run (radau3: {_f(rad)} s): the "
                        "bushings, housing and friction elements are stiff.")
        out.append(
            f"- **time_domain**: {_f(run['cpu_per_simulated_s'])} s CPU per simulated "
            f"second (real-time factor {_f(rtf)}), {_f(1 / rtf)}x short of real time. "
            f"Cause: {_f(prof['evaluations_per_simulated_s'])} derivative evaluations per "
            f"simulated second ({_f(run['steps_per_simulated_s'])} steps/s x "
            f"{_f(run['evaluations_per_step'])} evaluations per step: radau3's Newton "
            f"iterations plus finite-difference Jacobians over {prof['continuous_states']} "
            f"states) at {_f(1e3 * prof['derivative_evaluation_s'])} ms each (compiled "
            "leaf systems: Drake's SymbolicVectorSystem evaluation of the traced "
            "expressions, about 30-40 ns per expression node, plus the plant), i.e. "
            f"{_f(100 * prof['evaluation_share_of_cpu'])} % of the CPU time.{alt_txt} "
            "What would close it: fewer evaluations per step (AutoDiff or analytic "
            "Jacobians: the implicit integrators' Jacobian scheme is not exposed in "
            "pydrake 1.51's SimulatorConfig), or generated and compiled C code for the "
            "expressions with shared subexpressions; the periodic/linear methods avoid "
            "the time domain for steady states.")
    co = c.get("coupling", {})
    if "runs" in co and not co["target_met"]:
        out.append(
            "- **coupling**: error ratio cosim/monolithic "
            f"{_f(co['error_ratio_cosim_over_monolithic'])}, CPU ratio monolithic/cosim "
            f"{_f(co['cpu_ratio_monolithic_over_cosim'])}.")
    pe = c.get("peer", {})
    if "runs" in pe and not pe["target_met"]:
        r = pe["runs"].get("1e-06", {})
        out.append(
            f"- **peer**: the Drake rig takes {_f(pe['cpu_ratio_rig_over_scipy'])}x the "
            f"scipy oracle's CPU time at tolerance 1e-6 "
            f"({r.get('rig_derivative_evaluations')} derivative evaluations vs "
            f"{r.get('scipy_rhs_evaluations')} right-hand sides). Cause: each Drake "
            "evaluation runs several Python LeafSystems (steering, friction elements) "
            "through the System framework (port evaluation, caching, AutoDiff-capable "
            "TemplateSystem code), while the oracle is one plain Python function; Drake's "
            "radau3 also evaluates more often per step than scipy's Radau, which reuses "
            "its Jacobian and LU across steps. The tolerances are not equivalent either: "
            "at the same nominal tolerance scipy's error is lower (see the errors). What "
            "would close it: a C++ steering LeafSystem (or compiled symbolic dynamics) "
            "and Jacobian reuse.")
    for name in ("sweep", "diagnosis"):
        if c.get(name, {}).get("status") == "not available":
            out.append(f"- **{name}**: not measured: {c[name]['reason']}.")
    sw = c.get("sweep", {})
    if "periodic" in sw and not sw["target_met"]:
        per = sw["periodic"]
        out.append(
            f"- **sweep**: speed-up {sw['speed_up_periodic_over_time_cpu']:.3g}x per case, "
            f"worst periodic-vs-time difference {100 * sw['max_rel_diff_periodic_vs_time']:.2f}"
            f" %, sweep {per.get('warm_wall_s', float('nan')):.3g} s warm with per-speed "
            f"linearisations and {per.get('shared_linearisation_wall_s', float('nan')):.3g} s "
            "with one shared linearisation. Cause: each speed's linearisation (AutoDiff "
            "through the Diagram, ~0.1 s) dominates the ~0.02 s harmonic-balance solve; what "
            "closes it: the shared, speed-independence-checked linearisation of the study "
            "path for every sweep.")
    dg = c.get("diagnosis", {})
    if "wall_s" in dg and not dg["target_met"]:
        out.append(f"- **diagnosis**: {dg['wall_s']:.3g} s wall against 120 s.")
    return out
