"""The C firmware behind the Python stack's APIs, through cffi (`netsim._firmware`).

`binding` (the one import of the compiled module), `node` (FirmwareNode, the codec), `tfc`
(the C controller and neighbour table), `robot` (read views of the fused C robot).
"""
