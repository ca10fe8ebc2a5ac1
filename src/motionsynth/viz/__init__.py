"""Pictures of motion: animations (MP4, GIF) and pose strips (PNG, PDF). Needs the ``viz`` extra."""
