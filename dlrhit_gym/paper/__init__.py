"""The paper's experiments on the simulated hand (:mod:`.experiments`: ``dlrhit-gym reproduce`` and
``dlrhit-gym identify``).  It imports only the simulated hand (:mod:`dlrhit_gym.sim`) and the shared figures."""
