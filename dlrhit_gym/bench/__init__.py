"""The benchmarks behind ``dlrhit-gym bench``, as a package (``benchmarks/`` holds thin scripts over it and
the committed results).

- the controller-gain benchmark: :mod:`.design` (factors, sweep), :mod:`.protocol` (one run), :mod:`.runners`
  (in-process, process pool, Ray), :mod:`.report` (CSV, stability map, figures, ``report.md``) and
  :mod:`.gains` (its command line);
- :mod:`.throughput` and :mod:`.env_throughput`: tick and env-step cost against bare ``mj_step``;
- :mod:`.action_space`: the VICES-style action-space study.
"""
