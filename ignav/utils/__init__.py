"""Helpers the entry points share: run directories, instantiation, console output."""
