"""Result files: particle snapshots for ParaView, CSV series, JSON summaries."""
