"""Campaigns: a grid of scenarios × planners × seeds (× sweeps), the results store, local and Ray
backends, and the report (summary tables, CDFs, sweep plots).

:func:`main` is ``aavsim campaign``; :func:`build_campaign` and :func:`run_campaign`, both taking
a :class:`CampaignConfig`, are the Python API.
"""

from __future__ import annotations

from aavsim.campaign.grid import (
    Campaign,
    CampaignConfig,
    add_arguments,
    build_campaign,
    main,
    run_campaign,
)

__all__ = ["Campaign", "CampaignConfig", "add_arguments", "build_campaign", "main", "run_campaign"]
