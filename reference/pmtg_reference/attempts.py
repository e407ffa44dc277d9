"""The slow-walk transfer attempts since session 27 (issue 10's item 4), one table for the session scripts that read
their committed results: per attempt, the run folders' stem (`runs/<stem>-seedN`, the committed files
`docs/fidelity/sessionNN/<stem>-seedN.{best,final}-policy.json`) and the transfer JSON files that hold its rows.
Reads nothing itself."""

from __future__ import annotations

ATTEMPTS: dict[str, tuple[str, list[str]]] = {
    "attempt 24 (session 27, heading not observed)": (
        "walk-lead", ["docs/fidelity/session27/transfer-attempt24-25.json", "docs/fidelity/session27/transfer-attempt24-more.json"]),
    "attempt 28 (session 29, heading_cost 0.05)": (
        "walk-head", ["docs/fidelity/session29/transfer-attempt28.json", "docs/fidelity/session29/transfer-attempt28-more.json",
                      "docs/fidelity/session30/transfer-chooser.json", "docs/fidelity/session31/transfer-attempt28-seed9-10.json"]),
    "attempt 29 (session 30, yaw_torque -1:1)": (
        "walk-yawtq", ["docs/fidelity/session30/transfer-attempt29.json", "docs/fidelity/session30/transfer-attempt29-more.json"]),
    "attempt 30 (session 31, yaw_torque -0.5:0.5)": (
        "walk-yawtq05", ["docs/fidelity/session31/transfer-attempt30.json", "docs/fidelity/session31/transfer-attempt30-more.json"]),
    "attempt 31 (session 31, heading_cost 0.15)": ("walk-head15", ["docs/fidelity/session31/transfer-attempt31.json"]),
    "attempt 32 (session 32, heading_cost 0.02)": (
        "walk-head02", ["docs/fidelity/session32/transfer-attempt32.json", "docs/fidelity/session32/transfer-attempt32-more.json"]),
    "attempt 33 (session 32, stride_asymmetry -0.2:0.2)": (
        "walk-stride", ["docs/fidelity/session32/transfer-attempt33.json", "docs/fidelity/session32/transfer-attempt33-more.json"]),
    "attempt 34 (session 33, TG at 2.3 Hz, amplitude 0.5)": ("walk-op", ["docs/fidelity/session33/transfer-attempt34.json"]),
    "attempt 35 (session 33, tg_height_band 0.05)": ("walk-band", ["docs/fidelity/session33/transfer-attempt35.json"]),
}
