from npulse.host.cli import main

raise SystemExit(main())
