"""Mitsuba 3 XML scenes shipped with the project (package data, so installs carry them)."""
