"""Print the data-port link budget as the markdown table in docs/wire-format.md: for every supported data
baud rate, the largest gate (bins) whose frames fit the budget share of the line rate at the default
configuration's frame rate, and that gate's frame size and load. The numbers come from
fusegrasp.config.derive, the same code the config check and the firmware's sensorStart check mirror."""
from fusegrasp.config import default_config, derive
from fusegrasp.config.limits import load_limits


def rows() -> list[str]:
    lim = load_limits()["link"]
    cfg = default_config()
    d0 = derive(cfg)
    out = [f"At {d0.frame_rate_hz:g} fps, {d0.num_channels} channels, {d0.num_chirps} chirps per frame, "
           f"{100 * lim['budget_fraction']:.0f} % budget "
           f"(default gate: {cfg.gate.num_bins} bins, {d0.frame_bytes} B, {100 * d0.link_load:.1f} % "
           f"of {cfg.link.data_baud} baud):",
           "",
           "| data baud | budget per frame | largest gate (bins) | its frame | its load |",
           "|---|---|---|---|---|"]
    for baud in lim["data_baud_rates"]:
        d = derive(cfg.replace(link={"data_baud": baud}))
        m = d.max_gate_bins()
        budget = lim["budget_fraction"] * d.line_rate_bytes_s / d.frame_rate_hz
        if m == 0:
            out.append(f"| {baud} | {budget:.0f} B | 0 | | |")
            continue
        dm = derive(cfg.replace(link={"data_baud": baud}, gate={"num_bins": m}))
        cap = " (gate.max_bins)" if m == load_limits()["gate"]["max_bins"] else ""
        out.append(f"| {baud} | {budget:.0f} B | {m}{cap} | {dm.frame_bytes} B | {100 * dm.link_load:.1f} % |")
    return out


if __name__ == "__main__":
    print("\n".join(rows()))
