"""The robot agents: the thin layer that feeds a robot's stack from the world, on the engine.

`boundary` (what every agent reads of the world, once), `robot` (the Python stack's agent),
`firmware` (the C robot's agent). Agents read sensors and hand frames; they compute no metric.
"""
