"""Cross-cutting pieces every layer uses: errors, seeding, validation, assets."""
