control:
	rate_hz: 50
