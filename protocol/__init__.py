"""The netsim wire protocol and the pure, sans-IO on-robot mapping stack.

Nothing here owns a clock, a radio or a random source: time, observations and received bytes
come in as arguments, and the frames to broadcast go out as return values.
"""
