"""What tests (and a few benches) import: the session observer's view, two network namespaces and the sessions
across them, headless bags, the scripted tmux participant. The processes tests start are in test/scripts/."""
