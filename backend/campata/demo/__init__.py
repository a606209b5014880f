"""The demo scene: a generated viaduct in the style of the paper's Volto Santo viaduct."""
