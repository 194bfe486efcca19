# GUI tests: the off-screen station under its own Xvfb (issue 6). Label: gui.
