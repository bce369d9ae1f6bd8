"""The built-in rooms, one JSON room file each (package data)."""
