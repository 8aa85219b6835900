"""Registration of the subcommands that live beside their code (filled as they land)."""

REGISTER: list = []
