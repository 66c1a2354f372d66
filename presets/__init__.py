"""The paper's scenarios as JSON data files; see ftsmc.core.presets to load them."""
