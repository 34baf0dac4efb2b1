"""Flashing the xWR6843: meta image builder/validator (``metaimage``), ROM bootloader packets
(``protocol``), the flasher (``flasher``), and the ``metaimage`` / ``flash`` subcommands (``cli``).
See docs/flashing.md."""
