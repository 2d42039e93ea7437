"""The netsim discrete-event engine: robot tasks, the radio medium, the world and metrics."""
