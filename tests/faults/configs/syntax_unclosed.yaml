control: {rate_hz: 50
worker: [
