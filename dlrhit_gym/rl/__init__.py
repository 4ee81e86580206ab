"""The learning side: training (:mod:`.training`, :mod:`.callbacks`, :mod:`.normalization`, :mod:`.zoo`),
demonstrations and datasets (:mod:`.demos`, :mod:`.datasets`), evaluation (:mod:`.evaluation`,
:mod:`.policies`, :mod:`.seeds`, :mod:`.curves`, :mod:`.video`), the tasks' settings (:mod:`.tasks`) and the
optional dependencies (:mod:`.extras`).  It imports the envs and the simulated hand, never the other way.
"""
