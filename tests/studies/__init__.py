"""Tests of centauro_gait.studies (a package, so its conftest is not the top-level one)."""
