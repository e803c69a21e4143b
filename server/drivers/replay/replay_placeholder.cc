// Replaced by the replay sources.
