"""Campata: open digital-twin platform for civil infrastructure inspection."""
