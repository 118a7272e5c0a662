<?xml version="1.0"?>
<!-- Direct thruster: the thrust force equals what the engine delivers. -->
<direct name="Direct">
</direct>
