"""What the apps print: each Lightning log line once, without advertisements or foreign noise.

Lightning gives its `lightning` logger a console handler of its own and lets records propagate to
the root logger too; under Hydra (whose job logging owns the root logger: console and the run's
log file) every Lightning line would then appear twice. `quiet_lightning()` leaves the printing to
the root handlers, drops Lightning's "Tip: ... try installing" advertisements, and silences one
deprecation warning that Lightning's own code raises with recent torch versions, and Lightning's
per-key `sync_dist=True` advice under DDP (our epoch-level values are synced already).
"""

from __future__ import annotations

import logging
import warnings

_ADVERT = "💡 Tip:"


class _DropAdverts(logging.Filter):
    def filter(self, record: logging.LogRecord) -> bool:
        return not str(record.getMessage()).startswith(_ADVERT)


_FILTER = _DropAdverts()


def quiet_lightning() -> None:
    """Call after importing lightning (idempotent)."""
    root_has_handlers = bool(logging.getLogger().handlers)
    for name in ("lightning", "lightning.pytorch", "lightning.fabric"):
        logger = logging.getLogger(name)
        if root_has_handlers:
            # The root handlers (Hydra's console + log file) print these records.
            for handler in list(logger.handlers):
                if type(handler) is logging.StreamHandler:
                    logger.removeHandler(handler)
            logger.propagate = True
    for name in ("lightning.pytorch.utilities.rank_zero", "lightning.fabric.utilities.rank_zero"):
        logger = logging.getLogger(name)
        if _FILTER not in logger.filters:
            logger.addFilter(_FILTER)
    # Raised inside lightning.pytorch.utilities._pytree on each fit/test, not by our calls.
    warnings.filterwarnings("ignore", message=r".*isinstance\(treespec, LeafSpec\)")
    # Under DDP, Lightning advises sync_dist=True for every epoch-level key (18 lines per run). Ours
    # are torchmetrics values already computed across processes (GroupAccuracy, stop precision /
    # recall) or the same on every rank (the learning rate); a second reduction adds nothing, and
    # per-group keys logged by only some ranks would make it hang.
    warnings.filterwarnings(
        "ignore", message=r"It is recommended to use `self\.log\(.*sync_dist=True"
    )
