"""robocell.pipeline: optimize() chains the stages; verify() re-checks a plan."""
