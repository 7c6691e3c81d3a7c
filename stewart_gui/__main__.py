from stewart_gui.cli import main

if __name__ == "__main__":  # not when a spawned experiment process imports this module
    raise SystemExit(main())
