"""Connection URLs for MAVLink links: parsing only, no I/O.

The type and its parser live in flyer.config (the bottom layer, which imports nothing
from flyer), since a link URL is what the config's `vehicle.link` and `gcs.link` hold;
the link layer and its users import them from here.
"""

from flyer.config import LinkUrl, Scheme, parse_link_url

__all__ = ["LinkUrl", "Scheme", "parse_link_url"]
