"""End-to-end jobs that wire data, training, generation and evaluation together."""
