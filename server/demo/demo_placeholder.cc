// Replaced by the demo sources.
