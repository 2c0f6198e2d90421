"""Running a sweep: its states (:mod:`.cases`), the run folder on disk (:mod:`.output`; its
names and contents are :mod:`cellshrink.io.run_folder`), one case (:mod:`.case`), the serial and
pool drivers with signal handling (:mod:`.drivers`), the terminal display (:mod:`.display`) and
merging (:mod:`.merge`).

The package namespace stays light (no engine import): ``cellshrink list`` and ``merge`` start fast.
"""
