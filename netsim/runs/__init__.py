"""The run kinds and the one builder they share.

`swarm` builds a swarm from a scenario (world, EKF, TFC, agents and the meters that watch
them); `engine_run` runs one on the SimPy engine (`run_simulation`). The forged-robot study
(`forged`) and sweeps (`sweep`) run through `run_simulation`.
"""
