"""Metrics as torchmetrics: offline action accuracy (per split, per window index) and online Success/SPL.

Imports only torch and torchmetrics, so `models/` may use it.
"""

from __future__ import annotations

# ---------------------------------------------------------------------------------------------------
# offline (issue 4): action accuracy overall, per path type x difficulty, per window index
# ---------------------------------------------------------------------------------------------------


# ---------------------------------------------------------------------------------------------------
# online (issue 5): Success, SPL, SoftSPL aggregated over rollout episodes
# ---------------------------------------------------------------------------------------------------
