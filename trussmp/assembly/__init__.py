"""Building trusses: members as payloads, task lists, assembly sequences."""
