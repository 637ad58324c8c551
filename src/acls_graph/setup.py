"""ament_python package acls_graph; its metadata is declarative (setup.cfg)."""
from setuptools import setup

setup()
