"""A controller plugin for difftraj-sitl: see pd.py and docs/plugins.md."""
