from aspiration.cli import entry

entry()
