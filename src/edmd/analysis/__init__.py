"""Analyses: plain functions over recorded data returning Result objects."""
