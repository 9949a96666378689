"""Recording a run to SQLite (every Frame and every received sample, as they arrive), reading it
back, replaying it as a Frame stream or a Source, and exporting the deliverables from it."""
