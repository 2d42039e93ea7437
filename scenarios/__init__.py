"""The built-in scenarios: TOML files shipped as package data of `netsim.scenarios`."""
