"""Embedded targets: recorded vectors, the Cortex-M4F firmware test under QEMU, sizes and analysis."""
