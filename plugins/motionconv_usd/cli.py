"""``motion2usd IN OUT``: any readable motion to USD (.usda, .usdc, .usdz)."""

from __future__ import annotations

from motionconv.plugin_api import convert_script

main = convert_script(
    "motion2usd", "Convert any readable motion file to USD (UsdSkel).", to_format="usd"
)
