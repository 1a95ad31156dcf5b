"""Post-processing of result folders: snapshots and CSV series, centre-line
profiles and plan-view maps of the free surface, figures."""
