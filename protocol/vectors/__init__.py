"""Shared protocol test vectors (JSON) and the script that writes them."""
