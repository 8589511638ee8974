"""The contact plan: asperity systems, expected contacts (mean field) and candidate regions."""
