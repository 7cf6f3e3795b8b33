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
        return rows + [mem]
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
    for name, r in doc["cases"].items():
        if r.get("target"):
            lines.append(f"\n- **{name}** target: {r['target']}")
    return "\n".join(lines) + "\n"
