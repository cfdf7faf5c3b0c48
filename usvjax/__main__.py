from usvjax.cli.app import entry

entry()
