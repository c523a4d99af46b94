"""Pictures of parts and programs: PNG (matplotlib, optional ``viz`` extra, imported lazily),
a self-contained offline HTML viewer, and before/after comparisons of concatenation."""
