"""Looking at runs: matplotlib figures (:mod:`.figures`) and meshcat replays (:mod:`.meshcat`).

Both are optional extras (``pip install 'robust_impedance[viz]'``), imported only when used.
"""
