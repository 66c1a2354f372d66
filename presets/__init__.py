"""The paper's scenarios as JSON data files; see core.presets to load them."""
