"""The ground unit: panoramic camera, person detector, distance, localization, tracking, broadcast."""
