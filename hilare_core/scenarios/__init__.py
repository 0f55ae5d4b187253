"""The presets as scenario files (JSON), read with importlib.resources by hilare_core.presets."""
