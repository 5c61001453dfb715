"""Builtin secact plugins. Each subpackage is one plugin, registered by entry point exactly as a
third-party plugin is; the framework never imports them directly."""
