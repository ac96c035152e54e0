"""Code verification: manufactured solutions, dynamics against closed forms, the operator's spectrum."""
