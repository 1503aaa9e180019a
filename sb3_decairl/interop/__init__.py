"""Bridges to other libraries' types (imitation's demonstrations, policies and reward nets)."""
